# Open Job Description job: renders a shot of a pyrolight scene in chunks of frames, one task
# per chunk. Every task lights with the whole shot's hierarchy top level (--shot-frames), so
# chunks do not pop at their boundaries; a retried task skips the frames it already finished
# (--skip-existing); progress is reported in Open Job Description's own protocol
# (--progress openjd). Run it locally:
#   openjd run jobs/openjd/render_shot.yaml -p SceneFile=/abs/shot.toml -p ShotStart=1 \
#     -p ShotEnd=48 -p ChunkSize=8
# or submit it to AWS Deadline Cloud (see the README, "Render farms").
specificationVersion: jobtemplate-2023-09
extensions:
  - TASK_CHUNKING
name: "pyrolight {{Param.ShotStart}}-{{Param.ShotEnd}}"
description: >
  Renders frames ShotStart-ShotEnd of a pyrolight scene (whose volume.path and output.path
  carry a frame pattern such as ####) in chunks of ChunkSize frames.
parameterDefinitions:
  - name: SceneFile
    type: PATH
    objectType: FILE
    dataFlow: IN
    description: The scene file (TOML); its paths carry a frame pattern.
  - name: ShotStart
    type: INT
    default: 1
    description: First frame of the shot.
  - name: ShotEnd
    type: INT
    default: 48
    description: Last frame of the shot.
  - name: ChunkSize
    type: INT
    default: 8
    minValue: 1
    description: Frames per task.
  - name: Pyrolight
    type: STRING
    default: pyrolight
    description: The pyrolight executable (a name on PATH or an absolute path).
steps:
  - name: Render
    parameterSpace:
      taskParameterDefinitions:
        - name: Frames
          type: CHUNK[INT]
          range: "{{Param.ShotStart}}-{{Param.ShotEnd}}"
          chunks:
            defaultTaskCount: "{{Param.ChunkSize}}"
            rangeConstraint: CONTIGUOUS
    script:
      actions:
        onRun:
          command: "{{Param.Pyrolight}}"
          args:
            - render
            - "{{Param.SceneFile}}"
            - "--frames"
            - "{{Task.Param.Frames}}"
            - "--shot-frames"
            - "{{Param.ShotStart}}-{{Param.ShotEnd}}"
            - "--skip-existing"
            - "--progress"
            - openjd

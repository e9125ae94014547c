"""pyrolight from Python: render, bake, inspect and compare explosion caches.

The same operations as the command line, with the same scene file schema and the same rules:
an image from ``render`` is the CLI's image bit for bit, and an error is an exception whose class
(and ``code``) is the CLI's exit code. Rendering releases the GIL; Ctrl-C
(``KeyboardInterrupt``) stops a render or a bake within a unit of work and leaves no partial
file.

A *scene* is a path to a scene file (``str`` or ``os.PathLike``; relative paths in it resolve
against its folder), TOML text (a ``str`` with a newline), or a ``dict`` of the scene file's
tables (relative paths resolve against the current directory).

*overrides* are scene keys set over the scene, as ``--set`` sets them: a dict
``{"volume.density_scale": 8}`` or a list of ``"key=value"`` strings (TOML values).

*progress* is called as ``progress(fraction, stage)`` (fraction of the stage, 0–1) on the
calling thread while it waits, at most every 50 ms, with the latest progress (so a GUI host may
update its own progress bar from it); an exception it raises stops the work and is raised by
the call.
"""

import json
import math
import os
import warnings as _warnings

import numpy as np

from . import _native

__version__ = _native.__version__

__all__ = [
    "render",
    "render_frames",
    "bake",
    "light_rig",
    "info",
    "compare",
    "read_exr",
    "read_grids",
    "Frame",
    "Image",
    "PyrolightError",
    "InternalError",
    "UsageError",
    "InputError",
    "SceneError",
    "OutputError",
    "RefusedError",
    "RenderOverflowError",
    "FramesFailedError",
]


class PyrolightError(Exception):
    """A pyrolight failure; ``code`` is the CLI's exit code for it (README, "Exit codes")."""

    code = 1


class InternalError(PyrolightError):
    """An internal error (a bug): please report it. Exit code 1."""

    code = 1


class UsageError(PyrolightError):
    """A bad argument (a frame spec, a method name). Exit code 2."""

    code = 2


class InputError(PyrolightError):
    """An input cache or image could not be used: missing, corrupt, a grid missing or of the
    wrong type, NaN or negative values. Exit code 3."""

    code = 3


class SceneError(PyrolightError):
    """The scene (or an override) is invalid. Exit code 4."""

    code = 4


class OutputError(PyrolightError):
    """An output could not be written, or would have replaced an input. Exit code 5."""

    code = 5


class RefusedError(PyrolightError):
    """Refused before any work: the estimated memory or time exceeds the limits (``force=True``
    lifts them). Exit code 6."""

    code = 6


class RenderOverflowError(PyrolightError):
    """The render overflowed 32-bit floats (a non-finite pixel); nothing was written. Exit
    code 7."""

    code = 7


class FramesFailedError(PyrolightError):
    """Some frames of a batch failed (each named in the message); the others were written.
    Exit code 8 (or the code of the failure every frame shared)."""

    code = 8


def _scene_arg(scene, grids=None):
    """The scene as (kind, text) for the native module; with ``grids``, a dict scene without
    ``volume.path`` gets one that names the grids from memory in messages."""
    if grids and isinstance(scene, dict) and "path" not in scene.get("volume", {}):
        scene = {**scene, "volume": {**scene.get("volume", {}), "path": "memory.vdb"}}
    if isinstance(scene, dict):
        return "json", json.dumps(scene)
    if isinstance(scene, os.PathLike):
        return "path", os.fspath(scene)
    if isinstance(scene, str):
        return ("toml", scene) if "\n" in scene else ("path", scene)
    raise TypeError(f"scene: expected a path, TOML text or a dict, got {type(scene).__name__}")


def _toml_value(value):
    """A Python value as a TOML literal (what ``--set key=value`` takes)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, (int, float, str)):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, os.PathLike):
        return json.dumps(os.fspath(value))
    raise TypeError(f"override value {value!r}: expected a number, bool, string or list")


def _overrides_arg(overrides):
    if overrides is None:
        return []
    if isinstance(overrides, dict):
        return [f"{k}={_toml_value(v)}" for k, v in overrides.items()]
    if isinstance(overrides, str):
        return [overrides]
    return [str(o) for o in overrides]


def _grids_arg(grids):
    """``grids=`` for the native module: (name, dims, index origin, float32 bytes, mask bytes or
    None, column-major index → world matrix) per grid."""
    out = []
    for name, g in (grids or {}).items():
        if isinstance(g, dict):
            values, matrix = g["values"], g["world_from_index"]
            mask, origin = g.get("mask"), g.get("index_origin", (0, 0, 0))
        else:
            values, matrix, mask = (list(g) + [None])[:3]
            origin = (0, 0, 0)
        values = np.ascontiguousarray(values, dtype=np.float32)
        if values.ndim != 3:
            raise ValueError(f"grids['{name}']: expected a 3-D array, got shape {values.shape}")
        matrix = np.asarray(matrix, dtype=np.float64)
        if matrix.shape != (4, 4):
            raise ValueError(f"grids['{name}']: world_from_index must be 4×4, got {matrix.shape}")
        if mask is not None:
            mask = np.ascontiguousarray(mask, dtype=np.bool_)
            if mask.shape != values.shape:
                raise ValueError(f"grids['{name}']: the mask's shape {mask.shape} is not the values' {values.shape}")
            mask = mask.tobytes()
        cols = tuple(float(x) for x in matrix.T.ravel())
        out.append((str(name), tuple(values.shape), tuple(int(o) for o in origin), values.tobytes(), mask, cols))
    return out


def _warn(messages):
    for m in messages:
        _warnings.warn(m, RuntimeWarning, stacklevel=3)


class Image:
    """A rendered frame: every AOV as a float32 array (height × width × channels, top row
    first), the frame's stats, and ``write``.

    Planes: ``beauty`` (RGBA: linear RGB over the background, alpha = 1 − transmittance),
    ``emission``, ``scattering`` (single), ``multiple_scattering`` (RGB), ``depth`` (1 channel:
    the camera distance where the transmittance falls below ½, +inf where it never does), and
    where the scene asks for them ``motion`` (2: pixels per frame, x right, y up) and the
    surfaces' ``surface``, ``fire_light``, ``shadow_catcher``.
    """

    def __init__(self, native):
        self._native = native
        self.width = native.width
        self.height = native.height
        self.aovs = {
            name: np.frombuffer(data, dtype=np.float32).reshape(self.height, self.width, channels)
            for name, channels, data in native.planes()
        }
        for a in self.aovs.values():
            a.flags.writeable = False
        self.stats = json.loads(native.stats_json())
        self.warnings = list(native.warnings)

    def __getattr__(self, name):
        aovs = self.__dict__.get("aovs", {})
        if name in aovs:
            return aovs[name]
        raise AttributeError(f"Image has no attribute or AOV '{name}' (AOVs: {', '.join(aovs)})")

    @property
    def rgb(self):
        """The beauty's RGB (height × width × 3)."""
        return self.aovs["beauty"][:, :, :3]

    def write(self, path, png=None):
        """Writes the EXR at ``path`` (half or float as ``output.half`` says, every AOV, the
        metadata) and the PNG preview — beside it by default, at ``png`` if given, none if
        ``png`` is ``False`` — and the deep EXR where the scene asks for one, as ``pyrolight
        render -o path`` writes them: each complete before any replaces its target."""
        if png is False:
            png = ""
        elif png is not None:
            png = os.fspath(png)
        self._native.write(os.fspath(path), png)

    def __repr__(self):
        return f"<pyrolight.Image {self.width}×{self.height} {', '.join(self.aovs)}>"


def render(scene, *, frame=None, overrides=None, method=None, threads=None, progress=None, force=False, grids=None):
    """Renders one frame of ``scene`` and returns it as an :class:`Image` (nothing is written).

    ``frame``: the frame of a sequence (``volume.path`` with a frame pattern, and the camera
    file's camera of that frame), as ``--frames N``; ``None`` for a cache without a pattern.
    ``method``: ``lgh`` (default), ``reference``, ``pathtrace`` or ``manylight``. ``threads``:
    worker threads (0 or ``None``: the scene's ``render.threads``, by default every core).
    ``force``: lift the memory and time limits. Warnings are issued as ``RuntimeWarning``.

    ``grids``: the frame's float grids from memory instead of ``volume.path``'s file (which then
    only names them), a dict ``{name: (values, world_from_index)}`` or ``{name: (values,
    world_from_index, mask)}`` — ``values`` a 3-D float array indexed ``[i, j, k]`` from index
    (0, 0, 0), ``world_from_index`` the 4×4 matrix taking ``(i, j, k, 1)`` to world, ``mask`` the
    active voxels (default: every voxel that is not 0) — or ``{name: {"values", "world_from_index",
    "mask", "index_origin"}}`` as :func:`read_grids` returns them. The names are bound as a file's
    (``density``, ``flame``, ``temperature``, the presets' aliases); a grid from memory carries no
    creator metadata, so ``volume.voxel_centers = "auto"`` places it at the index (set ``"cell"``
    for a Blender domain's arrays). The voxels are checked as a file's (NaN, negative density).
    """
    kind, text = _scene_arg(scene, grids)
    native = _native.render(
        kind,
        text,
        frame=frame,
        overrides=_overrides_arg(overrides),
        method=method,
        threads=threads,
        force=force,
        progress=progress,
        grids=_grids_arg(grids),
    )
    image = Image(native)
    _warn(image.warnings)
    return image


def read_grids(path):
    """A VDB file's float grids as dense arrays: ``{name: {"values": float32 array indexed [i, j,
    k] from "index_origin", "mask": the active voxels, "index_origin": (i, j, k),
    "world_from_index": 4×4}}`` over each grid's bounds — what ``render(grids=…)`` takes."""
    out = {}
    for name, dims, origin, values, mask, cols in _native.read_grids(os.fspath(path)):
        out[name] = {
            "values": np.frombuffer(values, dtype=np.float32).reshape(dims),
            "mask": np.frombuffer(mask, dtype=np.bool_).reshape(dims),
            "index_origin": tuple(origin),
            "world_from_index": np.array(cols, dtype=np.float64).reshape(4, 4).T,
        }
    return out


class Frame:
    """A frame lit once: ``Frame(scene, frame=16)`` loads and lights the frame (the hierarchy,
    shadows, illumination cache and passes; ``render.method = "lgh"``), then ``render`` renders
    it from any camera in march time — look development and turntables. A view's image is the
    one :func:`render` makes of the same scene with the same view keys, bit for bit.

    The lighting lives on a worker thread of its own until the ``Frame`` is dropped; renders of
    one ``Frame`` run one at a time. ``lighting_stats`` holds the lighting's stage seconds.
    """

    def __init__(self, scene, *, frame=None, overrides=None, threads=None, progress=None, force=False, grids=None):
        kind, text = _scene_arg(scene, grids)
        self._native = _native.light_frame(
            kind,
            text,
            frame=frame,
            overrides=_overrides_arg(overrides),
            threads=threads,
            force=force,
            progress=progress,
            grids=_grids_arg(grids),
        )
        self.lighting_stats = json.loads(self._native.timings_json())
        _warn(self._native.warnings)

    def render(self, *, camera=None, resolution=None, spp=None, exposure=None, overrides=None, progress=None):
        """The frame seen by ``camera`` (a dict of ``[camera]`` keys: ``position``,
        ``look_at``, ``up``, ``fov``, …) at ``resolution`` (``[width, height]``) with ``spp``
        samples and the PNG ``exposure``; ``overrides`` may set other view keys (``camera.*``,
        ``render.spp``, ``render.seed``, ``render.adaptive_threshold``, ``render.background``,
        ``output.*`` but motion vectors). A key that changes the light is a
        :class:`UsageError`: light a new ``Frame`` for it."""
        keys = dict(overrides) if isinstance(overrides, dict) else {}
        extra = [] if isinstance(overrides, dict) else _overrides_arg(overrides)
        for k, v in (camera or {}).items():
            keys[f"camera.{k}"] = v
        if resolution is not None:
            keys["camera.resolution"] = list(resolution)
        if spp is not None:
            keys["render.spp"] = spp
        if exposure is not None:
            keys["output.exposure"] = exposure
        native = self._native.render(_overrides_arg(keys) + extra, progress=progress)
        image = Image(native)
        _warn(image.warnings)
        return image


def render_frames(
    scene,
    output,
    *,
    frames,
    shot_frames=None,
    frame_offset=None,
    skip_existing=False,
    stats=None,
    overrides=None,
    method=None,
    threads=None,
    progress=None,
    force=False,
):
    """Renders the frames ``frames`` (a spec: ``"1-48"``, ``"1-48x2"``, ``"1,5,10-20"``) of
    ``scene`` as ``pyrolight render --frames`` does — the hierarchy's levels fixed for the shot
    (``shot_frames``, default the frames themselves), each frame's failure its own — writing
    ``output`` (a frame pattern: ``out.{frame:04}.exr``) and the PNG beside each. ``frame_offset``:
    cache frame = shot frame + N. The stage ``progress`` hears is prefixed with the frame
    (``"frame 16 (2/10): illumination"``). Raises :class:`FramesFailedError` where some frames
    failed (the others are written)."""
    kind, text = _scene_arg(scene)
    messages = _native.render_frames(
        kind,
        text,
        os.fspath(output),
        frames=str(frames),
        shot_frames=None if shot_frames is None else str(shot_frames),
        frame_offset=frame_offset,
        skip_existing=skip_existing,
        stats=None if stats is None else os.fspath(stats),
        overrides=_overrides_arg(overrides),
        method=method,
        threads=threads,
        force=force,
        progress=progress,
    )
    _warn(messages)


def bake(
    scene,
    output,
    *,
    frames=None,
    shot_frames=None,
    frame_offset=None,
    skip_existing=False,
    stats=None,
    overrides=None,
    half=False,
    threads=None,
    progress=None,
    force=False,
):
    """Bakes the light the smoke scatters into a VDB at ``output`` beside the cache's grids
    (grid ``scatter``), as ``pyrolight bake`` does; ``frames`` (a spec, ``"1-48"``, or a
    number) bakes a sequence (``output`` then needs a frame pattern). Each frame's lines are
    printed on stderr as the CLI prints them. Raises :class:`FramesFailedError` where some frames
    failed (the others are written)."""
    kind, text = _scene_arg(scene)
    messages = _native.bake(
        kind,
        text,
        os.fspath(output),
        frames=None if frames is None else str(frames),
        shot_frames=None if shot_frames is None else str(shot_frames),
        frame_offset=frame_offset,
        skip_existing=skip_existing,
        stats=None if stats is None else os.fspath(stats),
        overrides=_overrides_arg(overrides),
        half=half,
        threads=threads,
        force=force,
        progress=progress,
    )
    _warn(messages)


def light_rig(scene, usd, *, frames=None, max_lights=256, shadowed=False, overrides=None, threads=None):
    """Writes the fire as a UsdLux light rig at ``usd`` (``.usda``: one SphereLight per light of
    one hierarchy level, time-sampled per frame) and the same data as JSON beside it, as
    ``pyrolight lights --usd`` does; ``frames`` (a spec) for a sequence, ``max_lights`` the
    budget, ``shadowed`` folds the smoke's shadowing into each light. Returns the paths
    ``(usd, json)``; the CLI's summary lines are printed."""
    kind, text = _scene_arg(scene)
    usd = os.fspath(usd)
    _warn(
        _native.light_rig(
            kind,
            text,
            usd,
            frames=None if frames is None else str(frames),
            max_lights=max_lights,
            shadowed=shadowed,
            overrides=_overrides_arg(overrides),
            threads=threads,
        )
    )
    return usd, os.path.splitext(usd)[0] + ".json"


def info(*paths, voxel_centers="auto"):
    """The grids of VDB files, one dict per grid (what ``pyrolight info --json`` prints)."""
    return json.loads(_native.info([os.fspath(p) for p in paths], voxel_centers))


def compare(reference, image):
    """The error of the EXR ``image`` against the EXR ``reference`` (``pyrolight compare``;
    ../shared/design/metrics.md): a dict with ``rel_rmse_lum``, ``rel_rmse_rgb``,
    ``mean_lum_ratio`` and the bright-pixel errors."""
    return json.loads(_native.compare(os.fspath(reference), [os.fspath(image)]))[0]


def read_exr(path):
    """The RGB of an EXR's first RGBA layer as a float32 array (height × width × 3)."""
    width, height, data = _native.read_exr(os.fspath(path))
    return np.frombuffer(data, dtype=np.float32).reshape(height, width, 3)

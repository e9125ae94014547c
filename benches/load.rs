//! Load time and peak memory of a real frame (density + flame + temperature).
//! Run: `cargo bench --bench load`.

#[path = "support/mod.rs"]
mod support;

use pyrolight::vdb::CacheFile;
use pyrolight::volume::{FrameGrids, GridBinding, GridRole};

fn main() {
    let data = support::shared_data();
    let mut report = String::from("# load benchmark\n\n| file | grids | median ms | min ms | grid memory MiB | peak RSS MiB (process) |\n|---|---|---|---|---|---|\n");
    for rel in ["mantaflow128/explosion.0016.vdb", "mantaflow256/explosion.0016.vdb"] {
        let file = CacheFile::new(data.join(rel));
        let load = || FrameGrids::load(&file, &GridBinding::default(), &GridRole::ALL).unwrap();
        let grids = load();
        let mem: usize = grids.roles().map(|(_, g)| g.memory_bytes()).sum();
        let (med, min) = support::time_runs(20, load);
        report += &format!(
            "| {rel} | {} | {:.1} | {:.1} | {:.1} | {:.1} |\n",
            grids.roles().count(),
            med * 1e3,
            min * 1e3,
            support::mib(mem as u64),
            support::mib(support::proc_status_bytes("VmHWM:"))
        );
    }
    support::write_report("load", &report);
}

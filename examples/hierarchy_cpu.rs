//! CPU cost of the hierarchy build, robust to a loaded machine: CPU time
//! of all this process's threads (from `/proc/self/task/*/schedstat`, in
//! ns) around `N` builds, alongside the wall time. Run single-threaded for
//! the cost of the work itself:
//!
//! `PTSEG_NUM_THREADS=1 cargo run --release --example hierarchy_cpu -- 000001 50`
//!
//! (`raw` scan by frame name from `../shared/data/kitti/training`; a second
//! argument sets `N`, a third `fg` uses the frame's foreground points.)

use std::time::Instant;

use ptseg_rs::HierarchyBuilder;

use ptseg_rs::testing as data;

/// CPU time of every thread of this process so far, in ns (Linux only;
/// 0 elsewhere, so the wall time is all there is).
fn cpu_ns() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else { return 0 };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .sum()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let frame = args.first().map_or("000001", String::as_str);
    let n: usize = args.get(1).and_then(|v| v.parse().ok()).unwrap_or(30);
    let dir = data::kitti_training().expect("../shared/data/kitti/training");
    let xyz = if args.get(2).is_some_and(|a| a == "fg") {
        data::foreground(&dir, frame)
    } else {
        data::read_scan(&dir, frame)
    };
    let builder = HierarchyBuilder::new();
    let warm = builder.build(&xyz).expect("hierarchy");
    let mut walls = Vec::with_capacity(n);
    let cpu0 = cpu_ns();
    for _ in 0..n {
        let t = Instant::now();
        let h = builder.build(&xyz).expect("hierarchy");
        walls.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(h.tree().len(), warm.tree().len());
    }
    let cpu = (cpu_ns() - cpu0) as f64 / 1e6 / n as f64;
    walls.sort_by(f64::total_cmp);
    println!(
        "{frame}: {} points, {} nodes, {n} builds on {} threads: CPU {cpu:.2} ms/build, wall median {:.2} ms, min {:.2} ms",
        xyz.len(),
        warm.tree().len(),
        ptseg_rs::num_threads(),
        walls[n / 2],
        walls[0]
    );
}

use ptseg_rs::eval::*;
use ptseg_rs::groundtruth::GroundTruth;
use ptseg_rs::kitti::KittiDataset;
use ptseg_rs::sim::*;
use ptseg_rs::hierarchy::HierarchyBuilder;

fn stats(name: &str, frames: Vec<(ptseg_rs::PointCloud, GroundTruth)>) {
    let bins = [0.0f32, 10.0, 20.0, 30.0, 40.0, 60.0, 80.0];
    let mut per: Vec<Vec<usize>> = vec![vec![]; bins.len()];
    let eps = [2.0f32, 1.0, 0.5, 0.25];
    let mut tables = vec![ErrorTable::default(); 4];
    let mut nfg = 0;
    for (cloud, gt) in &frames {
        let fg = gt.foreground(cloud).unwrap();
        nfg += fg.cloud.len();
        let xyz = fg.cloud.xyz_vec();
        for (k, pts) in fg.truth.box_points.iter().enumerate() {
            if fg.truth.boxes[k].class != "Car" || pts.is_empty() { continue; }
            let c: Vec<f32> = (0..3).map(|a| pts.iter().map(|&p| xyz[p as usize][a]).sum::<f32>() / pts.len() as f32).collect();
            let r = (c[0]*c[0]+c[1]*c[1]).sqrt();
            let b = bins.iter().rposition(|&x| r >= x).unwrap();
            per[b].push(pts.len());
        }
        let objs = GtObject::from_truth(&fg.truth);
        let h = HierarchyBuilder::new().build(&xyz).unwrap();
        for lv in 0..4 {
            let labels = h.tree().labels_at_level(lv as u8);
            let out = evaluate(&labels, &xyz, &objs, OverlapPolicy::SkipObject).unwrap();
            tables[lv].merge(&ErrorTable::from_outcomes(&out));
        }
    }
    println!("== {name}: {} frames, mean points {:.0}, mean fg {:.0}", frames.len(), frames.iter().map(|f| f.0.len()).sum::<usize>() as f64 / frames.len() as f64, nfg as f64 / frames.len() as f64);
    for (b, v) in per.iter().enumerate() {
        if v.is_empty() { continue; }
        let mut v = v.clone(); v.sort();
        println!("  cars {:>2}-{:<2} m: n={:3} median pts {:5}", bins[b], bins.get(b+1).copied().unwrap_or(99.0), v.len(), v[v.len()/2]);
    }
    for (lv, t) in tables.iter().enumerate() {
        println!("  EC({}) under {:.1} over {:.1} total {:.1} objects {}", eps[lv], t.all.under_pct(), t.all.over_pct(), t.all.total_pct(), t.all.objects);
        if lv == 1 { for (c, v) in &t.per_class { println!("     {c}: {:?}", v.0); } }
    }
}

fn main() {
    let ds = KittiDataset::open("../shared/data/kitti/training").unwrap();
    let real: Vec<_> = ds.iter().map(|f| { let f = f.unwrap(); let gt = GroundTruth::compute(&f.points, &f.labels.unwrap(), &f.calib); (f.points, gt) }).collect();
    stats("real", real);
    let cfg = SceneConfig { clutter: std::env::var("CLUTTER").is_ok(), ..SceneConfig::default() };
    let sim: Vec<_> = (0..8).map(|i| { let f = simulate_frame(&cfg, &Sensor::hdl64e(), frame_seed(1, i)); let gt = GroundTruth::compute(&f.scan.cloud, &f.labels, &f.calib); (f.scan.cloud, gt) }).collect();
    stats("sim", sim);
}

//! The ONNX scorer (feature `onnx`): the embedded models, the load checks
//! on models run by the real runtime, chunking and padding, and the whole
//! pipeline on real sweeps. Python's segments on the shared frames are
//! compared with the example's in `tests/python/test_rust_onnx.py`.
//!
//! ONNX Runtime is looked for as the scorer looks for it, then in the
//! repository's `.venv` (`make dev`); without it the tests say so and skip,
//! or fail under `PTSEG_REQUIRE_DATA=1`.

use std::path::PathBuf;

use ptseg_rs::testing as common;
use ptseg_rs::{
    preprocess, read_points, segment, segment_scan, EmbeddedModel, Error, FeatureConfig, GroundConfig, Objectness,
    OnnxOptions, OnnxScorer, Rng, ScanOptions, SegmentOptions,
};

/// The runtime to use: `None` when the scorer's own lookup finds one,
/// else the repository venv's, else skip (`Err`).
fn runtime() -> Result<Option<PathBuf>, ()> {
    let found = ptseg_rs::onnxruntime_candidates().into_iter().any(|p| p.components().count() > 1 && p.exists());
    if found {
        return Ok(None);
    }
    let lib = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/lib");
    let venv = std::fs::read_dir(&lib).into_iter().flatten().flatten().find_map(|py| {
        let capi = py.path().join("site-packages/onnxruntime/capi");
        std::fs::read_dir(capi)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .find(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("libonnxruntime.so.")))
    });
    if venv.is_some() {
        return Ok(venv);
    }
    let required = std::env::var(common::REQUIRE_DATA_ENV).is_ok_and(|v| v == "1");
    assert!(!required, "no ONNX Runtime library found and {}=1", common::REQUIRE_DATA_ENV);
    eprintln!("SKIPPED: no ONNX Runtime library (set ORT_DYLIB_PATH, or `make dev` for .venv's onnxruntime)");
    Err(())
}

fn options() -> Option<OnnxOptions> {
    let library = runtime().ok()?;
    Some(OnnxOptions { library, ..OnnxOptions::default() })
}

/// Preprocessed random blobs of `p` points, `n` of them.
fn batch(n: usize, p: usize, seed: u64) -> ptseg_rs::Features {
    let mut r = Rng::new(seed);
    let xyz: Vec<[f32; 3]> = (0..n * 50)
        .map(|i| [10.0 + (i / 50) as f32 + r.uniform(-1.0, 1.0), r.uniform(-1.0, 1.0), r.uniform(-1.7, 0.0)])
        .collect();
    let idx: Vec<Vec<u32>> = (0..n).map(|k| (k as u32 * 50..(k as u32 + 1) * 50).collect()).collect();
    let segments: Vec<&[u32]> = idx.iter().map(Vec::as_slice).collect();
    let keys: Vec<u64> = (0..n as u64).collect();
    preprocess(&xyz, &segments, &keys, &FeatureConfig { num_points: p, votes: 1, seed: 0 }).unwrap()
}

#[test]
fn embedded_models_load_with_their_sampling() {
    let Some(opts) = options() else { return };
    for (model, p, centres) in [(EmbeddedModel::Foreground, 128, 32), (EmbeddedModel::Sweep, 64, 16)] {
        let s = OnnxScorer::embedded_with(model, &opts).unwrap();
        assert_eq!(s.num_points(), p);
        assert_eq!(Objectness::num_points(&s), Some(p));
        assert_eq!(s.batch_size(), None);
        assert_eq!(s.name(), model.file_name());
        let levels = &s.sampling().expect("a PointNet++ model").levels;
        assert_eq!(levels.iter().map(|l| l.centres).collect::<Vec<_>>(), [centres, 8]);
        assert_eq!(levels[0].radii, [0.3, 0.8]);
        // Neither embedded model declares a smallest node: segment's default applies.
        assert_eq!(s.min_points(), None);
    }
    assert!(EmbeddedModel::Foreground.bytes().len() > 100_000);
}

#[test]
fn scores_do_not_depend_on_the_chunking() {
    let Some(opts) = options() else { return };
    let b = batch(150, 64, 3);
    let mut whole =
        OnnxScorer::embedded_with(EmbeddedModel::Sweep, &OnnxOptions { chunk_size: None, ..opts.clone() }).unwrap();
    let reference = whole.score(&b).unwrap();
    assert_eq!(reference.len(), 150);
    assert!(reference.iter().all(|s| (0.0..=1.0).contains(s)));
    for chunk in [1, 7, 64, 1000] {
        let mut s =
            OnnxScorer::embedded_with(EmbeddedModel::Sweep, &OnnxOptions { chunk_size: Some(chunk), ..opts.clone() })
                .unwrap();
        let got = s.score(&b).unwrap();
        let worst = got.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-6, "chunk {chunk}: max |diff| {worst}");
    }
    assert!(whole.score(&batch(0, 64, 0)).unwrap().is_empty());
}

#[test]
fn scores_do_not_depend_on_the_workers() {
    let Some(opts) = options() else { return };
    let b = batch(300, 64, 4);
    let one = OnnxOptions { workers: Some(1), threads: Some(1), ..opts.clone() };
    let reference = OnnxScorer::embedded_with(EmbeddedModel::Sweep, &one).unwrap().score(&b).unwrap();
    for (workers, chunk) in [(2, 64), (3, 7), (4, 1000), (8, 64)] {
        let o = OnnxOptions { workers: Some(workers), chunk_size: Some(chunk), ..opts.clone() };
        let mut s = OnnxScorer::embedded_with(EmbeddedModel::Sweep, &o).unwrap();
        assert_eq!(s.workers(), workers);
        let got = s.score(&b).unwrap();
        let worst = got.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-6, "{workers} workers, chunk {chunk}: max |diff| {worst}");
    }
    // Batches of one chunk or less are split over the workers too.
    let mut two =
        OnnxScorer::embedded_with(EmbeddedModel::Sweep, &OnnxOptions { workers: Some(2), ..opts.clone() }).unwrap();
    let mut single = OnnxScorer::embedded_with(EmbeddedModel::Sweep, &one).unwrap();
    for n in [1, 2, 5, 64, 65] {
        let small = batch(n, 64, 5);
        let (got, want) = (two.score(&small).unwrap(), single.score(&small).unwrap());
        assert_eq!(got.len(), n);
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-6, "{n} segments: max |diff| {worst}");
    }
    // The default runs one chunk per thread of the crate's budget.
    let s = OnnxScorer::embedded_with(EmbeddedModel::Sweep, &opts).unwrap();
    assert_eq!(s.workers(), ptseg_rs::num_threads());
    let given = OnnxOptions { threads: Some(2), ..opts.clone() };
    assert_eq!(OnnxScorer::embedded_with(EmbeddedModel::Sweep, &given).unwrap().workers(), 1);
    let e = OnnxScorer::embedded_with(EmbeddedModel::Sweep, &OnnxOptions { workers: Some(0), ..opts });
    assert!(matches!(&e, Err(Error::InvalidArgument { .. })) && e.unwrap_err().to_string().contains("workers"));
}

#[test]
fn bad_inputs_and_options_are_errors() {
    let Some(opts) = options() else { return };
    let mut s = OnnxScorer::embedded_with(EmbeddedModel::Foreground, &opts).unwrap();
    let e = s.score(&batch(2, 64, 1)).unwrap_err();
    assert!(matches!(e, Error::Scorer(_)) && e.to_string().contains("takes 128 points"), "{e}");
    let e = OnnxScorer::from_bytes_with(b"not a model", &opts).unwrap_err();
    assert!(matches!(e, Error::Model(_)) && e.to_string().contains("cannot load ONNX model <bytes>"), "{e}");
    let e = OnnxScorer::from_file_with("/nonexistent/model.onnx", &opts).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
    let e = OnnxScorer::embedded_with(EmbeddedModel::Sweep, &OnnxOptions { chunk_size: Some(0), ..opts.clone() });
    assert!(matches!(e, Err(Error::InvalidArgument { .. })));
    let other = OnnxOptions { library: Some("/elsewhere/libonnxruntime.so".into()), ..opts };
    let e = OnnxScorer::embedded_with(EmbeddedModel::Sweep, &other).unwrap_err();
    assert!(e.to_string().contains("already loaded"), "{e}");
    // The pipeline refuses a point count the model does not take.
    let e = segment(&[[0.0; 3]; 20], &mut s, &SegmentOptions::default()).unwrap_err();
    assert!(e.to_string().contains("the model takes 128 points per segment"), "{e}");
}

/// A hand-encoded ONNX model: `ReduceMean` over `axes` of a float input
/// `x` of shape `input`, output `y` of shape `output` (`None` a named
/// dynamic dimension).
fn mean_model(axes: &[i64], input: &[Option<i64>], output: &[Option<i64>]) -> Vec<u8> {
    fn varint(out: &mut Vec<u8>, mut v: u64) {
        while v >= 0x80 {
            out.push((v as u8) | 0x80);
            v >>= 7;
        }
        out.push(v as u8);
    }
    fn field(out: &mut Vec<u8>, num: u64, bytes: &[u8]) {
        varint(out, num << 3 | 2);
        varint(out, bytes.len() as u64);
        out.extend_from_slice(bytes);
    }
    fn int(out: &mut Vec<u8>, num: u64, v: i64) {
        varint(out, num << 3);
        varint(out, v as u64);
    }
    let value_info = |name: &str, dims: &[Option<i64>]| {
        let mut shape = Vec::new();
        for d in dims {
            let mut dim = Vec::new();
            match d {
                Some(v) => int(&mut dim, 1, *v),
                None => field(&mut dim, 2, b"batch"),
            }
            field(&mut shape, 1, &dim);
        }
        let mut tensor = Vec::new();
        int(&mut tensor, 1, 1); // FLOAT
        field(&mut tensor, 2, &shape);
        let mut ty = Vec::new();
        field(&mut ty, 1, &tensor);
        let mut vi = Vec::new();
        field(&mut vi, 1, name.as_bytes());
        field(&mut vi, 2, &ty);
        vi
    };
    let attr = |name: &str, ints: &[i64]| {
        let mut a = Vec::new();
        field(&mut a, 1, name.as_bytes());
        if name == "keepdims" {
            int(&mut a, 3, ints[0]);
            int(&mut a, 20, 2); // INT
        } else {
            ints.iter().for_each(|&v| int(&mut a, 8, v));
            int(&mut a, 20, 7); // INTS
        }
        a
    };
    let mut node = Vec::new();
    field(&mut node, 1, b"x");
    field(&mut node, 2, b"y");
    field(&mut node, 4, b"ReduceMean");
    field(&mut node, 5, &attr("axes", axes));
    field(&mut node, 5, &attr("keepdims", &[0]));
    let mut graph = Vec::new();
    field(&mut graph, 1, &node);
    field(&mut graph, 2, b"mean");
    field(&mut graph, 11, &value_info("x", input));
    field(&mut graph, 12, &value_info("y", output));
    let mut opset = Vec::new();
    field(&mut opset, 1, b"");
    int(&mut opset, 2, 13);
    let mut model = Vec::new();
    int(&mut model, 1, 8); // IR version
    field(&mut model, 8, &opset);
    field(&mut model, 7, &graph);
    model
}

#[test]
fn a_fixed_batch_is_padded_and_shapes_are_checked() {
    let Some(opts) = options() else { return };
    // Batch 2: five items go as 2 + 2 + (1 padded to 2).
    let mut s =
        OnnxScorer::from_bytes_with(&mean_model(&[1, 2], &[Some(2), Some(16), Some(3)], &[Some(2)]), &opts).unwrap();
    assert_eq!((s.num_points(), s.batch_size(), s.sampling()), (16, Some(2), None));
    let b = batch(5, 16, 9);
    let got = s.score(&b).unwrap();
    assert_eq!(got.len(), 5);
    for (k, g) in got.iter().enumerate() {
        let mean = b.item(k).iter().map(|&v| v as f64).sum::<f64>() / 48.0;
        assert!((*g as f64 - mean).abs() < 1e-5, "item {k}: {g} against {mean}");
    }
    let dynamic =
        OnnxScorer::from_bytes_with(&mean_model(&[1, 2], &[None, Some(16), Some(3)], &[None]), &opts).unwrap();
    assert_eq!(dynamic.batch_size(), None);
    for (input, want) in [([None, None, Some(3)], "P fixed"), ([None, Some(16), Some(4)], "P fixed")] {
        let e = OnnxScorer::from_bytes_with(&mean_model(&[1, 2], &input, &[None]), &opts).unwrap_err();
        assert!(matches!(e, Error::Model(_)) && e.to_string().contains(want), "{e}");
    }
    // Per point, not per segment.
    let e = OnnxScorer::from_bytes_with(&mean_model(&[2], &[None, Some(16), Some(3)], &[None, Some(16)]), &opts);
    let e = e.unwrap_err().to_string();
    assert!(e.contains("the output is y float32 (?, 16)"), "{e}");
}

#[test]
fn real_sweeps_segment_with_the_sweep_model() {
    let Some(opts) = options() else { return };
    let Some(dir) = common::kitti_training() else { return };
    let mut scorer = OnnxScorer::embedded_with(EmbeddedModel::Sweep, &opts).unwrap();
    let mut options = SegmentOptions::default();
    options.features.num_points = scorer.num_points();
    let scan = ScanOptions { ground: Some(GroundConfig::default()), ..ScanOptions::default() };
    let raw = read_points(dir.join("velodyne/000001.bin")).unwrap();
    let a = segment_scan(&raw, &mut scorer, &scan, &options).unwrap();
    assert!(a.len() > 100, "{} segments", a.len());
    assert!(a.segmentation.scores.iter().all(|s| (0.0..=1.0).contains(s)));
    assert_eq!(a.segmentation.stats.scorer_calls, 1, "avg scores every node in one call");
    let b = segment_scan(&raw, &mut scorer, &scan, &SegmentOptions { batch_size: Some(100), ..options }).unwrap();
    assert_eq!(a.labels, b.labels, "the batch size changed the segments");
}

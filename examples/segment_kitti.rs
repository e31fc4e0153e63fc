//! Segments a LiDAR sweep with an embedded objectness model and prints one
//! line per segment: its oriented box (centre, size, yaw) and its score.
//!
//! ```sh
//! source .venv/bin/activate   # or ORT_DYLIB_PATH=.../onnxruntime/capi/libonnxruntime.so.1.x.y
//! cargo run --release --example segment_kitti --features onnx -- velodyne/000001.bin
//! ```
//!
//! By default the file (any format `read_points` reads) is a whole sweep:
//! `segment_scan` removes the ground and scores with the sweep model, as
//! Python's `ptseg_rs.segment_scan(points)` does with its defaults, and
//! gives the same segments. `--foreground` instead segments the points
//! inside the frame's KITTI boxes (`../label_2/ID.txt`, `../calib/ID.txt`
//! beside the `velodyne/` folder) with the foreground model, as
//! `ptseg_rs.segment(ground_truth(...).foreground()[0])` does: the paper's
//! protocol.
//!
//! Options: `--model FILE.onnx` scores with another model, `--labels OUT`
//! writes each point's label, one per line (sweeps: -1 ground, -2
//! cropped; `--foreground`: the foreground points, in file order),
//! `--repeat N` runs N times and reports the median times, `--quiet` leaves
//! out the segment lines.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use ptseg_rs::eval::GroundTruth;
use ptseg_rs::{
    describe_segments, read_calib, read_labels, read_points, segment, segment_scan, BoxMethod, Objective, OnnxScorer,
    RawCloud, ScanOptions, ScanSegmentation, SegmentGeometry, SegmentOptions, Segmentation,
};

struct Args {
    file: PathBuf,
    foreground: bool,
    model: Option<PathBuf>,
    labels: Option<PathBuf>,
    repeat: usize,
    quiet: bool,
}

const USAGE: &str =
    "usage: segment_kitti FILE [--foreground] [--model FILE.onnx] [--labels OUT] [--repeat N] [--quiet]";

fn parse_args() -> Result<Args, String> {
    let mut args = std::env::args_os().skip(1);
    let (mut file, mut foreground, mut model, mut labels, mut repeat, mut quiet) = (None, false, None, None, 1, false);
    while let Some(a) = args.next() {
        let mut value = |name: &str| args.next().ok_or(format!("{name} needs a value"));
        match a.to_str() {
            Some("--foreground") => foreground = true,
            Some("--quiet") => quiet = true,
            Some("--model") => model = Some(PathBuf::from(value("--model")?)),
            Some("--labels") => labels = Some(PathBuf::from(value("--labels")?)),
            Some("--repeat") => {
                let v = value("--repeat")?;
                repeat =
                    v.to_str().and_then(|s| s.parse().ok()).filter(|&n| n > 0).ok_or("--repeat: expected N >= 1")?;
            }
            Some("-h" | "--help") => return Err(USAGE.into()),
            Some(s) if s.starts_with("--") => return Err(format!("unknown option {s}\n{USAGE}")),
            _ if file.is_none() => file = Some(PathBuf::from(a)),
            _ => return Err(format!("one input file, please\n{USAGE}")),
        }
    }
    let file = file.ok_or(USAGE)?;
    Ok(Args { file, foreground, model, labels, repeat, quiet })
}

/// The KITTI label and calibration files of a `velodyne/ID.bin`.
fn kitti_siblings(file: &Path) -> Result<(PathBuf, PathBuf), String> {
    let id = file.file_stem().ok_or("no file name")?;
    let root = file.parent().and_then(Path::parent).ok_or("expected a file in a KITTI velodyne/ folder")?;
    let txt = |dir: &str| root.join(dir).join(id).with_extension("txt");
    Ok((txt("label_2"), txt("calib")))
}

/// What is segmented: a whole sweep, or the points inside a frame's boxes.
enum Input {
    Sweep(RawCloud),
    Foreground { xyz: Vec<[f32; 3]>, total: usize },
}

fn read_input(args: &Args) -> ptseg_rs::Result<Input> {
    if !args.foreground {
        return Ok(Input::Sweep(read_points(&args.file)?));
    }
    let (label, calib) = kitti_siblings(&args.file).map_err(|e| ptseg_rs::Error::invalid("file", e))?;
    let cloud = ptseg_rs::read_bin(&args.file)?;
    let truth = GroundTruth::compute(&cloud, &read_labels(&label)?, &read_calib(&calib)?);
    Ok(Input::Foreground { xyz: truth.foreground(&cloud)?.cloud.xyz_vec(), total: cloud.len() })
}

/// One result, whichever way it was made.
// One value per run: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Outcome {
    Sweep(ScanSegmentation),
    Foreground(Segmentation),
}

impl Outcome {
    fn segmentation(&self) -> &Segmentation {
        match self {
            Outcome::Sweep(s) => &s.segmentation,
            Outcome::Foreground(s) => s,
        }
    }

    /// Per point of the input: the segment, or a negative label.
    fn labels(&self) -> Vec<i64> {
        match self {
            Outcome::Sweep(s) => s.labels.clone(),
            Outcome::Foreground(s) => s.labels.iter().map(|&l| l as i64).collect(),
        }
    }

    /// Each segment's boxes, in the input frame.
    fn geometry(&self, input: &Input) -> Vec<SegmentGeometry> {
        match (self, input) {
            (Outcome::Sweep(s), _) => s.geometry(BoxMethod::LShape),
            (Outcome::Foreground(s), Input::Foreground { xyz, .. }) => {
                let segments: Vec<Vec<u32>> = (0..s.len()).map(|k| s.segment(k).to_vec()).collect();
                describe_segments(xyz, &segments, BoxMethod::LShape)
            }
            (Outcome::Foreground(_), Input::Sweep(_)) => {
                unreachable!("a foreground result comes from a foreground input")
            }
        }
    }

    fn summary(&self, input: &Input) -> String {
        match (self, input) {
            (Outcome::Sweep(s), _) => {
                let c = s.prepared.counts;
                format!("{} points, {} ground, {} kept, {} segments", c.input, c.ground, c.kept, s.len())
            }
            (Outcome::Foreground(s), Input::Foreground { xyz, total }) => {
                format!("{total} points, {} in boxes, {} segments", xyz.len(), s.len())
            }
            (Outcome::Foreground(s), Input::Sweep(_)) => format!("{} segments", s.len()),
        }
    }
}

/// The call Python makes: `segment_scan(points)` or `segment(foreground)`,
/// with the defaults, `P` and the small-node score from the model (not
/// under the sweep's segment cost, where small nodes score 0, as in
/// Python).
fn run(input: &Input, scorer: &mut OnnxScorer) -> ptseg_rs::Result<Outcome> {
    let mut options = match input {
        Input::Foreground { .. } => SegmentOptions::default(),
        Input::Sweep(_) => SegmentOptions::sweep(),
    };
    options.features.num_points = scorer.num_points();
    if let Some(small) = scorer.small_score().filter(|_| options.objective != Objective::Sum) {
        options.small_score = small;
    }
    if let (Input::Foreground { .. }, Some(n)) = (input, scorer.min_points()) {
        options.min_points = n;
    }
    Ok(match input {
        Input::Foreground { xyz, .. } => Outcome::Foreground(segment(xyz, scorer, &options)?),
        Input::Sweep(raw) => Outcome::Sweep(segment_scan(raw, scorer, &ScanOptions::default(), &options)?),
    })
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    match main_with(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("segment_kitti: {e}");
            ExitCode::FAILURE
        }
    }
}

fn main_with(args: &Args) -> ptseg_rs::Result<()> {
    let t = Instant::now();
    let mut scorer = match (&args.model, args.foreground) {
        (Some(path), _) => OnnxScorer::from_file(path)?,
        (None, true) => OnnxScorer::embedded_foreground()?,
        (None, false) => OnnxScorer::embedded_sweep()?,
    };
    let load_s = t.elapsed().as_secs_f64();
    let input = read_input(args)?;
    let mut runs = Vec::with_capacity(args.repeat);
    let mut outcome = None;
    for _ in 0..args.repeat {
        let t = Instant::now();
        let o = run(&input, &mut scorer)?;
        runs.push((t.elapsed().as_secs_f64(), o.segmentation().stats.scoring_s));
        outcome = Some(o);
    }
    let o = outcome.expect("at least one run");
    let median = |k: usize| {
        let mut v: Vec<f64> = runs.iter().map(|r| if k == 0 { r.0 } else { r.1 }).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2] * 1e3
    };
    let mut text = format!(
        "{}: {}; model {} (P = {}, loaded in {:.0} ms); {:.1} ms per run, scoring {:.1} ms (median of {})\n",
        args.file.display(),
        o.summary(&input),
        scorer.name(),
        scorer.num_points(),
        load_s * 1e3,
        median(0),
        median(1),
        args.repeat
    );
    if !args.quiet {
        text.push_str("segment points score centre_x centre_y centre_z length width height yaw\n");
        for (k, (g, s)) in o.geometry(&input).iter().zip(&o.segmentation().scores).enumerate() {
            let (c, d) = (g.obb.center, g.obb.size);
            text.push_str(&format!(
                "{k} {} {s:.4} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.3}\n",
                g.num_points, c[0], c[1], c[2], d[0], d[1], d[2], g.obb.yaw
            ));
        }
    }
    // A closed pipe (`| head`) is not an error worth a panic.
    match std::io::stdout().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => return Err(ptseg_rs::Error::io("<stdout>", e)),
        _ => {}
    }
    if let Some(path) = &args.labels {
        let text: String = o.labels().iter().map(|l| format!("{l}\n")).collect();
        std::fs::write(path, text).map_err(|e| ptseg_rs::Error::io(path, e))?;
    }
    Ok(())
}

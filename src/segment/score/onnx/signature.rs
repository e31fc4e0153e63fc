//! What an objectness model must look like, checked once at load: the
//! rules of the Python `OnnxScorer`, on a plain description of the model's
//! inputs and outputs so that they are tested without a runtime.

use crate::error::{Error, Result};
use crate::segment::sampling::{SaLevel, SamplingConfig};

/// The metadata key holding a PointNet++ model's sampling configuration.
pub(super) const SAMPLING_KEY: &str = "ptseg.sampling";
/// The metadata key of the score a model declares for nodes under
/// `min_points`.
pub(super) const SMALL_SCORE_KEY: &str = "ptseg.small_score";

/// The declared small-node score, checked: a number in `[0, 1]`.
pub(super) fn small_score(name: &str, raw: Option<&str>) -> Result<Option<f32>> {
    let Some(raw) = raw else { return Ok(None) };
    match raw.trim().parse::<f32>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(Some(v)),
        _ => Err(Error::Model(format!("{name}: metadata {SMALL_SCORE_KEY} = {raw:?}: expected a score in [0, 1]"))),
    }
}

/// The metadata key of the smallest node a model was trained to score.
pub(super) const MIN_POINTS_KEY: &str = "ptseg.min_points";

/// The declared smallest node, checked: a whole number of points, at least 1.
pub(super) fn min_points(name: &str, raw: Option<&str>) -> Result<Option<usize>> {
    let Some(raw) = raw else { return Ok(None) };
    match raw.trim().parse::<usize>() {
        Ok(v) if v >= 1 => Ok(Some(v)),
        _ => Err(Error::Model(format!(
            "{name}: metadata {MIN_POINTS_KEY} = {raw:?}: expected a whole number of points >= 1"
        ))),
    }
}

/// Element type of a model input or output, as far as the checks care.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Elem {
    F32,
    I64,
    /// Anything else, by its name.
    Other(String),
}

/// One input or output: name, element type, dimensions (`None`: dynamic).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Port {
    pub name: String,
    pub elem: Elem,
    pub dims: Vec<Option<i64>>,
}

impl std::fmt::Display for Port {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let dims: Vec<String> = self.dims.iter().map(|d| d.map_or("?".into(), |d| d.to_string())).collect();
        let elem = match &self.elem {
            Elem::F32 => "float32",
            Elem::I64 => "int64",
            Elem::Other(s) => s.as_str(),
        };
        write!(f, "{} {elem} ({})", self.name, dims.join(", "))
    }
}

/// A model that passed the checks: how to feed it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Signature {
    /// The float input `(batch, P, 3)`.
    pub points: String,
    /// `P`.
    pub num_points: usize,
    /// The batch size when fixed.
    pub batch_size: Option<usize>,
    /// The scores output.
    pub output: String,
    /// The sampling configuration of a model with index inputs.
    pub sampling: Option<SamplingConfig>,
}

const EXPECTED: &str = "expected one float input of shape (batch, P, 3) and one output of shape (batch,) or (batch, 1)";
const EXPECTED_SAMPLING: &str = "expected a float input 'points' of shape (batch, P, 3) plus the int64 sampling \
     inputs (fps1, group1_0, ...) that the metadata 'ptseg.sampling' describes";

/// Checks a model's inputs, outputs and `ptseg.sampling` metadata (`what`
/// names the model in messages).
pub(super) fn check(what: &str, inputs: &[Port], outputs: &[Port], sampling: Option<&str>) -> Result<Signature> {
    let found = || {
        let list = |ports: &[Port]| ports.iter().map(Port::to_string).collect::<Vec<_>>().join(", ");
        format!("found inputs [{}] and outputs [{}]", list(inputs), list(outputs))
    };
    let err = |detail: String| Error::Model(format!("{what}: {detail}"));
    if outputs.len() != 1 || inputs.is_empty() {
        return Err(err(format!("{EXPECTED}; {}", found())));
    }
    let (points, config) = if inputs.len() == 1 {
        (&inputs[0], None)
    } else {
        let Some(raw) = sampling else {
            return Err(err(format!(
                "{EXPECTED}; {} (a model with several inputs must list its sampling-index inputs in the \
                 metadata '{SAMPLING_KEY}')",
                found()
            )));
        };
        let config = parse_sampling(raw).map_err(|e| err(format!("cannot read '{SAMPLING_KEY}' = {raw:?}: {e}")))?;
        (
            check_index_inputs(inputs, &config).map_err(|e| err(format!("{EXPECTED_SAMPLING}{e}; {}", found())))?,
            Some(config),
        )
    };
    if points.elem != Elem::F32 {
        return Err(err(format!("{EXPECTED} (float32); the input is {points}")));
    }
    let fixed_p = points.dims.get(1).copied().flatten().filter(|&p| p > 0);
    if points.dims.len() != 3 || points.dims[2] != Some(3) || fixed_p.is_none() {
        return Err(err(format!("{EXPECTED} with P fixed; the input is {points}")));
    }
    let out = &outputs[0];
    if !(out.dims.len() == 1 || (out.dims.len() == 2 && out.dims[1] == Some(1))) {
        return Err(err(format!("{EXPECTED}; the output is {out}")));
    }
    if out.elem != Elem::F32 {
        return Err(err(format!("{EXPECTED} (float32 scores); the output is {out}")));
    }
    let (batch, obatch) = (points.dims[0], out.dims[0]);
    if let (Some(b), Some(o)) = (batch, obatch) {
        if b != o {
            return Err(err(format!("{EXPECTED}; input batch {b} but output batch {o}")));
        }
    }
    if batch.is_some_and(|b| b < 1) {
        return Err(err(format!("{EXPECTED}; the input is {points}")));
    }
    Ok(Signature {
        points: points.name.clone(),
        num_points: fixed_p.unwrap_or_default() as usize,
        batch_size: batch.map(|b| b as usize),
        output: out.name.clone(),
        sampling: config,
    })
}

/// Checks that the inputs are exactly `points` plus the index inputs of
/// `config`, each int64 `(batch, shape...)`; returns `points`. The error
/// is the detail to append to the expectation.
fn check_index_inputs<'a>(inputs: &'a [Port], config: &SamplingConfig) -> std::result::Result<&'a Port, String> {
    let want = config.outputs();
    let names: Vec<&str> = want.iter().map(|(n, _)| n.as_str()).collect();
    let mut have: Vec<&str> = inputs.iter().map(|p| p.name.as_str()).filter(|n| *n != "points").collect();
    let mut sorted = names.clone();
    sorted.sort_unstable();
    have.sort_unstable();
    let points = inputs.iter().find(|p| p.name == "points");
    let Some(points) = points.filter(|_| have == sorted && inputs.len() == names.len() + 1) else {
        return Err(format!(", i.e. points + {sorted:?}"));
    };
    for (name, shape) in &want {
        let port = inputs.iter().find(|p| &p.name == name).expect("names checked above");
        let ok = port.elem == Elem::I64
            && port.dims.len() == shape.len() + 1
            && port.dims[1..].iter().zip(shape).all(|(d, &s)| *d == Some(s as i64));
        if !ok {
            return Err(format!("; input {port}, expected (batch, {shape:?})"));
        }
    }
    Ok(points)
}

/// Parses `ptseg.sampling`: JSON `[[centres, [radii...], [samples...]], ...]`
/// (radii as the Python scorer reads them: a double narrowed to f32).
pub(super) fn parse_sampling(raw: &str) -> std::result::Result<SamplingConfig, String> {
    let mut p = Parser { s: raw.as_bytes(), at: 0 };
    let value = p.value()?;
    p.skip_ws();
    if p.at != p.s.len() {
        return Err(format!("unexpected text at byte {}", p.at));
    }
    let levels = value.list("the configuration")?;
    let mut out = Vec::with_capacity(levels.len());
    for (l, level) in levels.iter().enumerate() {
        let parts = level.list("a level")?;
        let [centres, radii, samples] = parts else {
            return Err(format!("level {l}: expected [centres, radii, samples], got {} items", parts.len()));
        };
        let radii = radii.list("radii")?.iter().map(|r| r.number().map(|v| v as f32)).collect::<Result<_, _>>()?;
        let samples = samples.list("samples")?.iter().map(Json::count).collect::<Result<_, _>>()?;
        out.push(SaLevel { centres: centres.count()?, radii, samples });
    }
    let config = SamplingConfig { levels: out };
    config.validate().map_err(|e| e.to_string())?;
    Ok(config)
}

/// The JSON this metadata uses: numbers and lists of them.
#[derive(Debug)]
enum Json {
    Number(f64),
    List(Vec<Json>),
}

impl Json {
    fn list(&self, what: &str) -> std::result::Result<&[Json], String> {
        match self {
            Json::List(v) => Ok(v),
            Json::Number(n) => Err(format!("expected a list for {what}, got {n}")),
        }
    }

    fn number(&self) -> std::result::Result<f64, String> {
        match self {
            Json::Number(n) => Ok(*n),
            Json::List(_) => Err("expected a number, got a list".into()),
        }
    }

    fn count(&self) -> std::result::Result<usize, String> {
        let n = self.number()?;
        if n.fract() != 0.0 || !(0.0..=u32::MAX as f64).contains(&n) {
            return Err(format!("expected a whole number, got {n}"));
        }
        Ok(n as usize)
    }
}

struct Parser<'a> {
    s: &'a [u8],
    at: usize,
}

impl Parser<'_> {
    fn skip_ws(&mut self) {
        while self.s.get(self.at).is_some_and(|c| c.is_ascii_whitespace()) {
            self.at += 1;
        }
    }

    fn value(&mut self) -> std::result::Result<Json, String> {
        self.skip_ws();
        match self.s.get(self.at) {
            Some(b'[') => {
                self.at += 1;
                let mut items = Vec::new();
                self.skip_ws();
                if self.s.get(self.at) == Some(&b']') {
                    self.at += 1;
                    return Ok(Json::List(items));
                }
                loop {
                    items.push(self.value()?);
                    self.skip_ws();
                    match self.s.get(self.at) {
                        Some(b',') => self.at += 1,
                        Some(b']') => {
                            self.at += 1;
                            return Ok(Json::List(items));
                        }
                        _ => return Err(format!("expected ',' or ']' at byte {}", self.at)),
                    }
                }
            }
            Some(c) if c.is_ascii_digit() || *c == b'-' => {
                let start = self.at;
                while self.s.get(self.at).is_some_and(|c| c.is_ascii_digit() || b"+-.eE".contains(c)) {
                    self.at += 1;
                }
                let text = std::str::from_utf8(&self.s[start..self.at]).map_err(|e| e.to_string())?;
                text.parse::<f64>().map(Json::Number).map_err(|_| format!("bad number {text:?} at byte {start}"))
            }
            _ => Err(format!("expected a number or a list at byte {}", self.at)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_score_metadata_is_checked() {
        assert_eq!(small_score("m", None).unwrap(), None);
        assert_eq!(small_score("m", Some("0.5")).unwrap(), Some(0.5));
        for bad in ["1.5", "-0.1", "nan", "half"] {
            let err = small_score("m.onnx", Some(bad)).unwrap_err().to_string();
            assert!(err.contains("m.onnx") && err.contains("ptseg.small_score"), "{err}");
        }
    }

    #[test]
    fn min_points_metadata_is_checked() {
        assert_eq!(min_points("m", None).unwrap(), None);
        assert_eq!(min_points("m", Some("3")).unwrap(), Some(3));
        for bad in ["0", "-3", "2.5", "three"] {
            let err = min_points("m.onnx", Some(bad)).unwrap_err().to_string();
            assert!(err.contains("m.onnx") && err.contains("ptseg.min_points"), "{err}");
        }
    }

    fn port(name: &str, elem: Elem, dims: &[Option<i64>]) -> Port {
        Port { name: name.into(), elem, dims: dims.to_vec() }
    }

    const B: Option<i64> = None;

    fn scores() -> Vec<Port> {
        vec![port("score", Elem::F32, &[B])]
    }

    /// The inputs of a model with `config`, `points` first.
    fn pointnet_inputs(config: &SamplingConfig, p: i64) -> Vec<Port> {
        let mut v = vec![port("points", Elem::F32, &[B, Some(p), Some(3)])];
        for (name, shape) in config.outputs() {
            let mut dims = vec![B];
            dims.extend(shape.iter().map(|&s| Some(s as i64)));
            v.push(port(&name, Elem::I64, &dims));
        }
        v
    }

    const EMBEDDED: &str = "[[32, [0.3, 0.8], [8, 16]], [8, [1.0, 2.5], [8, 16]]]";

    #[test]
    fn parses_the_embedded_configuration() {
        let c = parse_sampling(EMBEDDED).unwrap();
        assert_eq!(c.levels.len(), 2);
        assert_eq!(c.levels[0], SaLevel { centres: 32, radii: vec![0.3, 0.8], samples: vec![8, 16] });
        assert_eq!(c.levels[1].radii, vec![1.0, 2.5]);
        for bad in ["", "[[32, [0.3], [8]]", "[[32, [0.3], [8]]] x", "[[32.5, [0.3], [8]]]", "[[32, [0.3], [8, 9]]]"] {
            assert!(parse_sampling(bad).is_err(), "{bad:?}");
        }
        assert!(parse_sampling("[]").unwrap().levels.is_empty());
    }

    #[test]
    fn accepts_a_plain_and_a_pointnet_model() {
        let plain = check("m", &[port("x", Elem::F32, &[B, Some(64), Some(3)])], &scores(), None).unwrap();
        assert_eq!((plain.num_points, plain.batch_size, plain.sampling), (64, None, None));
        let config = parse_sampling(EMBEDDED).unwrap();
        let mut inputs = pointnet_inputs(&config, 128);
        inputs.rotate_left(2); // order does not matter
        let out = [port("y", Elem::F32, &[Some(8), Some(1)])];
        inputs.iter_mut().for_each(|p| p.dims[0] = Some(8));
        let s = check("m", &inputs, &out, Some(EMBEDDED)).unwrap();
        assert_eq!((s.points.as_str(), s.num_points, s.batch_size), ("points", 128, Some(8)));
        assert_eq!(s.sampling, Some(config));
    }

    #[test]
    fn rejects_what_the_python_scorer_rejects() {
        let ok_in = [port("x", Elem::F32, &[B, Some(64), Some(3)])];
        let cases: Vec<(Vec<Port>, Vec<Port>, &str)> = vec![
            (ok_in.to_vec(), vec![], "expected one float input"),
            (vec![port("x", Elem::F32, &[B, None, Some(3)])], scores(), "P fixed"),
            (vec![port("x", Elem::F32, &[B, Some(64), Some(4)])], scores(), "P fixed"),
            (vec![port("x", Elem::F32, &[B, Some(64)])], scores(), "P fixed"),
            (vec![port("x", Elem::I64, &[B, Some(64), Some(3)])], scores(), "the input is x int64"),
            (ok_in.to_vec(), vec![port("y", Elem::F32, &[B, Some(2)])], "the output is y"),
            (ok_in.to_vec(), vec![port("y", Elem::F32, &[B, B])], "the output is y"),
            (ok_in.to_vec(), vec![port("y", Elem::Other("float16".into()), &[B])], "float32 scores"),
            (
                vec![port("x", Elem::F32, &[Some(4), Some(64), Some(3)])],
                vec![port("y", Elem::F32, &[Some(2)])],
                "input batch 4 but output batch 2",
            ),
        ];
        for (inputs, outputs, want) in cases {
            let e = check("model.onnx", &inputs, &outputs, None).unwrap_err().to_string();
            assert!(e.starts_with("model: model.onnx: "), "{e}");
            assert!(e.contains(want), "{e} should say {want:?}");
        }
    }

    #[test]
    fn checks_index_inputs_against_the_metadata() {
        let config = parse_sampling(EMBEDDED).unwrap();
        let inputs = pointnet_inputs(&config, 128);
        let e = check("m", &inputs, &scores(), None).unwrap_err().to_string();
        assert!(e.contains("must list its sampling-index inputs"), "{e}");
        let e = check("m", &inputs, &scores(), Some("[[32]]")).unwrap_err().to_string();
        assert!(e.contains("cannot read 'ptseg.sampling'"), "{e}");
        let mut missing = inputs.clone();
        missing.pop();
        let e = check("m", &missing, &scores(), Some(EMBEDDED)).unwrap_err().to_string();
        assert!(e.contains("i.e. points + [\"fps1\", \"fps2\""), "{e}");
        let mut wrong = inputs.clone();
        wrong[2].dims[2] = Some(9);
        let e = check("m", &wrong, &scores(), Some(EMBEDDED)).unwrap_err().to_string();
        assert!(e.contains("input group1_0 int64 (?, 32, 9), expected (batch, [32, 8])"), "{e}");
        let mut wrong = inputs;
        wrong[1].elem = Elem::Other("int32".into());
        assert!(check("m", &wrong, &scores(), Some(EMBEDDED)).is_err());
    }
}

//! Typed columns: every field of a file in its own storage type.

use std::path::Path;

use super::{try_vec, RawCloud, Scalar, INTENSITY_NAMES};
use crate::error::{Error, Result};

macro_rules! columns {
    ($($variant:ident($t:ty) = $scalar:ident, $name:literal;)*) => {
        /// The values of one field, in the file's storage type.
        #[derive(Debug, Clone, PartialEq)]
        #[non_exhaustive]
        pub enum Column {
            $(
                #[doc = concat!("`", $name, "` values.")]
                $variant(Vec<$t>),
            )*
        }

        impl Column {
            /// Number of values.
            pub fn len(&self) -> usize {
                match self { $(Column::$variant(v) => v.len(),)* }
            }

            /// True when there is no value.
            pub fn is_empty(&self) -> bool {
                self.len() == 0
            }

            /// Value `i` as `f64` (exact for every type but 64-bit integers
            /// beyond 2^53).
            pub fn get(&self, i: usize) -> f64 {
                match self { $(Column::$variant(v) => v[i] as f64,)* }
            }

            /// The numpy name of the storage type (`"float32"`, `"uint16"`, ...).
            pub fn dtype(&self) -> &'static str {
                match self { $(Column::$variant(_) => $name,)* }
            }

            pub(crate) fn scalar(&self) -> Scalar {
                match self { $(Column::$variant(_) => Scalar::$scalar,)* }
            }

            /// An empty column of `scalar` with room for `n` values.
            pub(crate) fn with_capacity(scalar: Scalar, n: usize, path: &Path) -> Result<Column> {
                Ok(match scalar { $(Scalar::$scalar => Column::$variant(try_vec(n, path, "a field")?),)* })
            }

            /// Appends the value at the start of `b`.
            pub(crate) fn push_bytes(&mut self, b: &[u8], little: bool) {
                match self {
                    $(Column::$variant(v) => {
                        const N: usize = size_of::<$t>();
                        let mut a = [0u8; N];
                        a.copy_from_slice(&b[..N]);
                        v.push(if little { <$t>::from_le_bytes(a) } else { <$t>::from_be_bytes(a) });
                    })*
                }
            }

            /// Appends value `i` as little-endian bytes.
            pub(crate) fn write_le(&self, i: usize, out: &mut Vec<u8>) {
                match self { $(Column::$variant(v) => out.extend_from_slice(&v[i].to_le_bytes()),)* }
            }
        }
    };
}

columns! {
    I8(i8) = I8, "int8";
    U8(u8) = U8, "uint8";
    I16(i16) = I16, "int16";
    U16(u16) = U16, "uint16";
    I32(i32) = I32, "int32";
    U32(u32) = U32, "uint32";
    I64(i64) = I64, "int64";
    U64(u64) = U64, "uint64";
    F32(f32) = F32, "float32";
    F64(f64) = F64, "float64";
}

impl Column {
    /// Appends the number `tok` (ascii data), or says why it is not one of
    /// this type. Floats take the nearest value (what PCL reads), integers
    /// must be integral and in range.
    pub(crate) fn push_text(&mut self, tok: &str) -> std::result::Result<(), String> {
        macro_rules! int {
            ($v:expr, $t:ty) => {{
                let x = match tok.parse::<i128>() {
                    Ok(x) => <$t>::try_from(x).ok(),
                    Err(_) => tok
                        .parse::<f64>()
                        .ok()
                        .filter(|f| f.fract() == 0.0 && f.abs() < 1e20)
                        .and_then(|f| <$t>::try_from(f as i128).ok()),
                };
                $v.push(x.ok_or_else(|| format!("expected an integer of type {}, got {tok:?}", stringify!($t)))?)
            }};
        }
        let float = || tok.parse::<f64>().map_err(|_| format!("expected a number, got {tok:?}"));
        match self {
            Column::I8(v) => int!(v, i8),
            Column::U8(v) => int!(v, u8),
            Column::I16(v) => int!(v, i16),
            Column::U16(v) => int!(v, u16),
            Column::I32(v) => int!(v, i32),
            Column::U32(v) => int!(v, u32),
            Column::I64(v) => int!(v, i64),
            Column::U64(v) => int!(v, u64),
            Column::F32(v) => v.push(float()? as f32),
            Column::F64(v) => v.push(float()?),
        }
        Ok(())
    }

    /// Value `i` as text: integers exactly, floats in their shortest
    /// round-trip form.
    pub(crate) fn text(&self, i: usize) -> String {
        match self {
            Column::I8(v) => v[i].to_string(),
            Column::U8(v) => v[i].to_string(),
            Column::I16(v) => v[i].to_string(),
            Column::U16(v) => v[i].to_string(),
            Column::I32(v) => v[i].to_string(),
            Column::U32(v) => v[i].to_string(),
            Column::I64(v) => v[i].to_string(),
            Column::U64(v) => v[i].to_string(),
            Column::F32(v) => super::float_text(v[i] as f64, false),
            Column::F64(v) => super::float_text(v[i], true),
        }
    }
}

/// One named field: `count` values per point, row-major (value `k` of point
/// `i` at `i * count + k`).
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// The name in the file (PCD, PLY: lower case as read).
    pub name: String,
    /// Values per point (PCD `COUNT`; 1 elsewhere).
    pub count: usize,
    /// The values.
    pub values: Column,
}

impl Field {
    /// A field of one value per point.
    pub fn new(name: impl Into<String>, values: Column) -> Field {
        Field { name: name.into(), count: 1, values }
    }

    /// The `label` field: one `int32` per point. Fails on a label outside
    /// `int32`.
    pub fn labels(labels: &[i64]) -> Result<Field> {
        let mut v = Vec::with_capacity(labels.len());
        for (k, &l) in labels.iter().enumerate() {
            v.push(
                i32::try_from(l)
                    .map_err(|_| Error::invalid("labels", format!("label {l} of point {k} does not fit int32")))?,
            );
        }
        Ok(Field::new("label", Column::I32(v)))
    }
}

/// Every field of a point-cloud file, one row per point in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointFields {
    /// Number of points.
    pub len: usize,
    /// `[height, width]` of an organised cloud, `None` otherwise.
    pub shape: Option<[usize; 2]>,
    /// The fields, in file order.
    pub fields: Vec<Field>,
}

impl PointFields {
    /// The field named `name`.
    pub fn get(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// The cloud of fields `x`, `y`, `z` (required, one value each) and the
    /// first intensity field found (`intensity`, `reflectance`,
    /// `remission`, `scalar_intensity`, `i`). `path` names the file in
    /// errors.
    pub fn to_raw(&self, path: &Path) -> Result<RawCloud> {
        if let Some(f) = self.fields.iter().find(|f| f.values.len() != self.len.saturating_mul(f.count)) {
            let msg = format!("field {} has {} values for {} points of {}", f.name, f.values.len(), self.len, f.count);
            return Err(Error::invalid("fields", msg));
        }
        let coord = |name: &str| match self.get(name) {
            Some(f) if f.count == 1 => Ok(&f.values),
            Some(f) => {
                Err(Error::parse(path, None, format!("field {name} has {} values per point, expected 1", f.count)))
            }
            None => Err(Error::parse(
                path,
                None,
                format!(
                    "the file needs fields x, y and z, has {}",
                    self.fields.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ")
                ),
            )),
        };
        let (x, y, z) = (coord("x")?, coord("y")?, coord("z")?);
        let mut xyz = try_vec(self.len, path, "the points")?;
        xyz.extend((0..self.len).map(|i| [x.get(i), y.get(i), z.get(i)]));
        let intensity = INTENSITY_NAMES
            .iter()
            .find_map(|n| self.get(n).filter(|f| f.count == 1))
            .map(|f| (0..self.len).map(|i| f.values.get(i) as f32).collect());
        Ok(RawCloud { xyz, intensity, shape: self.shape })
    }
}

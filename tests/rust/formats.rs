//! Point-cloud file formats: round trips and clear errors on bad input.

use std::path::{Path, PathBuf};

use ptseg_rs::Error;
use ptseg_rs::{
    parse_npy, parse_pcd, parse_ply, read_fields, read_points, write_points, write_points_with, Column, Field,
    RawCloud, WriteOptions,
};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ptseg-formats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Far-away coordinates with sub-millimetre parts: f64 must survive.
fn sample(intensity: bool) -> RawCloud {
    let mut rng = ptseg_rs::Rng::new(9);
    let xyz: Vec<[f64; 3]> = (0..257)
        .map(|_| [4e5 + rng.unit_f64() * 100.0, -3e5 + rng.unit_f64() * 100.0, rng.unit_f64() * 10.0 - 2.0])
        .collect();
    let i = intensity.then(|| (0..xyz.len()).map(|k| (k % 100) as f32 / 100.0).collect());
    RawCloud::new(xyz, i)
}

#[test]
fn every_format_round_trips() {
    for ext in ["npy", "pcd", "ply"] {
        for binary in [true, false] {
            if ext == "npy" && !binary {
                continue;
            }
            for double in [true, false] {
                for intensity in [true, false] {
                    let cloud = sample(intensity);
                    let path = tmp(&format!("rt-{binary}-{double}-{intensity}.{ext}"));
                    write_points(&path, &cloud, WriteOptions { binary, double, intensity: true, compressed: false })
                        .unwrap();
                    let back = read_points(&path).unwrap();
                    let what = format!("{ext} binary={binary} double={double} intensity={intensity}");
                    assert_eq!(back.len(), cloud.len(), "{what}");
                    assert_eq!(back.intensity.is_some(), intensity, "{what}");
                    assert_eq!(back.intensity, cloud.intensity, "{what}");
                    for (a, b) in back.xyz.iter().zip(&cloud.xyz) {
                        for k in 0..3 {
                            if double {
                                assert_eq!(a[k], b[k], "{what}");
                            } else {
                                assert_eq!(a[k], b[k] as f32 as f64, "{what}");
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(feature = "las")]
#[test]
fn las_and_laz_round_trip_to_the_millimetre() {
    let cloud = sample(true);
    for ext in ["las", "laz"] {
        let path = tmp(&format!("rt.{ext}"));
        write_points(&path, &cloud, WriteOptions::default()).unwrap();
        let back = read_points(&path).unwrap();
        assert_eq!(back.len(), cloud.len(), "{ext}");
        // [0, 1] reflectance survives within 1/65535.
        for (a, b) in back.intensity.as_ref().unwrap().iter().zip(cloud.intensity.as_ref().unwrap()) {
            assert!((a - b).abs() <= 0.5 / 65535.0 + 1e-7, "{ext}: {a} vs {b}");
        }
        for (a, b) in back.xyz.iter().zip(&cloud.xyz) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() <= 0.0005 + 1e-9, "{ext}: {} vs {}", a[k], b[k]);
            }
        }
    }
    let path = tmp("bad.las");
    std::fs::write(&path, b"LASF but not really").unwrap();
    names(read_points(&path).unwrap_err(), "bad.las");
}

#[test]
fn kitti_bin_dispatches_and_upper_case_extensions_work() {
    let cloud = ptseg_rs::PointCloud::from_xyz(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], "c").unwrap();
    let path = tmp("a.bin");
    ptseg_rs::write_bin(&path, &cloud).unwrap();
    let raw = read_points(&path).unwrap();
    assert_eq!(raw.recentred([0.0; 3]).unwrap(), cloud);
    let upper = tmp("B.PCD");
    write_points(&upper, &raw, WriteOptions::default()).unwrap();
    assert_eq!(read_points(&upper).unwrap(), raw);
}

#[test]
fn pcl_style_files_with_extra_fields_and_nan_rows() {
    let text = "# .PCD v.7 - Point Cloud Data file format\nVERSION .7\nFIELDS x y z rgb ring\nSIZE 4 4 4 4 2\nTYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n1 2 3 4.2e6 5\nnan nan nan 0 0\n7 8 9 1 2\n";
    let c = parse_pcd(text.as_bytes(), Path::new("x.pcd")).unwrap();
    // The NaN row stays in place, so per-point results line up with the file.
    assert_eq!(c.len(), 3);
    assert_eq!((c.xyz[0], c.xyz[2]), ([1.0, 2.0, 3.0], [7.0, 8.0, 9.0]));
    assert!(!c.is_valid(1) && c.is_valid(0) && c.invalid_count() == 1);
    assert!(c.intensity.is_none());
    let f = read_fields_of(text.as_bytes(), "x.pcd");
    assert_eq!(f.get("ring").unwrap().values, Column::U16(vec![5, 0, 2]));
    assert_eq!(f.get("rgb").unwrap().values.dtype(), "float32");
    // Binary with a u8 intensity and a padding field of count 3.
    let mut bytes = b"VERSION 0.7\nFIELDS x y z _ intensity\nSIZE 8 8 8 4 1\nTYPE F F F F U\nCOUNT 1 1 1 3 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary\n".to_vec();
    for (p, i) in [([1.5f64, 2.5, 3.5], 7u8), ([4e5, -1.0, 0.25], 200)] {
        for v in p {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        bytes.extend_from_slice(&[0u8; 12]);
        bytes.push(i);
    }
    let c = parse_pcd(&bytes, Path::new("y.pcd")).unwrap();
    assert_eq!(c.xyz, vec![[1.5, 2.5, 3.5], [4e5, -1.0, 0.25]]);
    assert_eq!(c.intensity, Some(vec![7.0, 200.0]));
}

#[test]
fn pcd_binary_compressed() {
    // Two points x y z intensity as float32 columns, LZF-coded by hand: a
    // literal run for x and y, a back reference that repeats y's 8 bytes as
    // z, and a literal run for the intensities.
    let (x, y, i) = ([1.0f32, 2.0], [3.0f32, -4.0], [0.25f32, 0.5]);
    let col = |v: [f32; 2]| v.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>();
    let mut lzf = vec![15u8];
    lzf.extend(col(x));
    lzf.extend(col(y));
    // Length 8 = (6 << 5) + 2, distance 8 = ((0 << 8) | 7) + 1.
    lzf.extend([6u8 << 5, 7]);
    lzf.push(7);
    lzf.extend(col(i));
    let mut bytes =
        b"VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary_compressed\n".to_vec();
    bytes.extend((lzf.len() as u32).to_le_bytes());
    bytes.extend(32u32.to_le_bytes());
    bytes.extend(&lzf);
    let c = parse_pcd(&bytes, Path::new("z.pcd")).unwrap();
    assert_eq!(c.xyz, vec![[1.0, 3.0, 3.0], [2.0, -4.0, -4.0]]);
    assert_eq!(c.intensity, Some(vec![0.25, 0.5]));
    // A reference before the start of the data is an error, not a panic.
    let n = bytes.len();
    bytes[n - lzf.len()] = 1 << 5;
    let msg = parse_pcd(&bytes, Path::new("z.pcd")).unwrap_err().to_string();
    assert!(msg.contains("z.pcd") && msg.contains("binary_compressed"), "{msg}");
}

#[test]
fn ply_with_faces_and_big_endian() {
    let text = "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n1 2 3 255\n4 5 6 0\n3 0 1 1\n";
    let c = parse_ply(text.as_bytes(), Path::new("m.ply")).unwrap();
    assert_eq!(c.xyz, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    // Faces before vertices, binary big-endian: the list must be skipped.
    let mut bytes = b"ply\nformat binary_big_endian 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\nproperty float intensity\nend_header\n".to_vec();
    bytes.push(3);
    for k in 0..3i32 {
        bytes.extend_from_slice(&k.to_be_bytes());
    }
    for v in [1.25f64, -2.0, 4e5] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    bytes.extend_from_slice(&0.5f32.to_be_bytes());
    let c = parse_ply(&bytes, Path::new("b.ply")).unwrap();
    assert_eq!(c.xyz, vec![[1.25, -2.0, 4e5]]);
    assert_eq!(c.intensity, Some(vec![0.5]));
}

#[test]
fn npy_fortran_order_and_big_endian() {
    // shape (2, 3), Fortran order: columns stored one after the other.
    let header = "{'descr': '>f8', 'fortran_order': True, 'shape': (2, 3), }";
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for v in [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    let c = parse_npy(&bytes, Path::new("f.npy")).unwrap();
    assert_eq!(c.xyz, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
}

/// Every field of `bytes` written to a file named `name`.
fn read_fields_of(bytes: &[u8], name: &str) -> ptseg_rs::PointFields {
    let path = tmp(name);
    std::fs::write(&path, bytes).unwrap();
    read_fields(&path).unwrap()
}

/// The message of `err`, which must name `file`.
fn names(err: Error, file: &str) -> String {
    let msg = err.to_string();
    assert!(msg.contains(file), "error {msg:?} does not name {file}");
    msg
}

#[test]
fn bad_input_gives_clear_errors_naming_the_file() {
    let cloud = sample(true);
    // Unknown extension.
    let msg = names(read_points(tmp("scan.xyz")).unwrap_err(), "scan.xyz");
    assert!(msg.contains("unsupported point-cloud extension"), "{msg}");
    assert!(write_points(tmp("scan.e57"), &cloud, WriteOptions::default()).is_err());
    // Missing file.
    let err = read_points(tmp("missing.pcd")).unwrap_err();
    assert!(matches!(err, Error::Io { .. }));
    names(err, "missing.pcd");
    // Malformed PCD headers.
    for (name, text, want) in [
        ("nofields.pcd", "VERSION 0.7\nPOINTS 1\nDATA ascii\n1 2 3\n", "no FIELDS"),
        ("noxyz.pcd", "FIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2 3\n", "needs fields x, y and z"),
        ("counts.pcd", "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2 3\n", "3 fields but 2 sizes"),
        ("key.pcd", "FIELDS x y z\nBOGUS 1\nDATA ascii\n", "unknown PCD header key"),
        ("nodata.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\n", "ends before its DATA"),
        (
            "size.pcd",
            "FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2 3\n",
            "unsupported TYPE F SIZE 3",
        ),
        ("word.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 two 3\n", "expected a number"),
        ("short.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 3\nDATA ascii\n1 2 3\n", "truncated"),
        (
            "lzf.pcd",
            "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n",
            "truncated: binary_compressed",
        ),
    ] {
        let path = tmp(name);
        std::fs::write(&path, text).unwrap();
        let msg = names(read_points(&path).unwrap_err(), name);
        assert!(msg.contains(want), "{name}: {msg}");
    }
    // Truncated binaries of every format.
    for ext in ["npy", "pcd", "ply", "bin"] {
        let path = tmp(&format!("trunc.{ext}"));
        write_points(&path, &cloud, WriteOptions::default()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 7]).unwrap();
        let name = format!("trunc.{ext}");
        let msg = names(read_points(&path).unwrap_err(), &name);
        assert!(msg.contains("truncated") || msg.contains("multiple of"), "{ext}: {msg}");
    }
    // Not the claimed format at all.
    for ext in ["npy", "ply"] {
        let path = tmp(&format!("garbage.{ext}"));
        std::fs::write(&path, b"hello world\n").unwrap();
        names(read_points(&path).unwrap_err(), &format!("garbage.{ext}"));
    }
}

/// A cloud with NaN rows, organised 4 x 8, with labels and a ring field.
fn organised() -> (RawCloud, Vec<Field>) {
    let mut cloud = sample(true);
    cloud.xyz.truncate(32);
    cloud.intensity.as_mut().unwrap().truncate(32);
    for k in [3, 9, 10, 31] {
        cloud.xyz[k] = [f64::NAN; 3];
    }
    cloud.shape = Some([4, 8]);
    let labels: Vec<i64> = (0..32).map(|k| if k % 5 == 0 { -3 } else { k % 4 }).collect();
    let ring = Field::new("ring", Column::U16((0..32).map(|k| (k / 8) as u16).collect()));
    (cloud, vec![Field::labels(&labels).unwrap(), ring])
}

#[test]
fn labelled_files_round_trip_with_every_field() {
    let (cloud, extra) = organised();
    let mut cases = vec![];
    for (binary, compressed) in [(false, false), (true, false), (true, true)] {
        cases.push(("pcd", WriteOptions { binary, compressed, double: true, ..WriteOptions::default() }));
    }
    for binary in [false, true] {
        cases.push(("ply", WriteOptions { binary, double: true, ..WriteOptions::default() }));
    }
    for (ext, options) in cases {
        let path = tmp(&format!("lab-{}-{}.{ext}", options.binary, options.compressed));
        write_points_with(&path, &cloud, &extra, options).unwrap();
        let f = read_fields(&path).unwrap();
        let what = format!("{ext} {options:?}");
        assert_eq!(f.get("label").unwrap().values, extra[0].values, "{what}");
        assert_eq!(f.get("ring").unwrap().values, extra[1].values, "{what}");
        let back = f.to_raw(&path).unwrap();
        assert_eq!(back.len(), 32, "{what}");
        for k in 0..32 {
            assert_eq!(back.is_valid(k), cloud.is_valid(k), "{what} row {k}");
            if cloud.is_valid(k) {
                assert_eq!(back.xyz[k], cloud.xyz[k], "{what} row {k}");
            }
        }
        // PCD keeps the organised shape.
        assert_eq!(back.shape, if ext == "pcd" { Some([4, 8]) } else { None }, "{what}");
    }
    // LAS cannot store NaN: the valid rows, with labels as extra bytes.
    let keep: Vec<usize> = (0..32).filter(|&k| cloud.is_valid(k)).collect();
    let valid = RawCloud::new(
        keep.iter().map(|&k| cloud.xyz[k]).collect(),
        Some(keep.iter().map(|&k| cloud.intensity.as_ref().unwrap()[k]).collect()),
    );
    let pick = |f: &Field| match &f.values {
        Column::I32(v) => Field::new(f.name.clone(), Column::I32(keep.iter().map(|&k| v[k]).collect())),
        Column::U16(v) => Field::new(f.name.clone(), Column::U16(keep.iter().map(|&k| v[k]).collect())),
        _ => unreachable!(),
    };
    let extra: Vec<Field> = extra.iter().map(pick).collect();
    for ext in ["las", "laz"] {
        let path = tmp(&format!("lab.{ext}"));
        write_points_with(&path, &valid, &extra, WriteOptions::default()).unwrap();
        let f = read_fields(&path).unwrap();
        assert_eq!(f.get("label").unwrap().values, extra[0].values, "{ext}");
        assert_eq!(f.get("ring").unwrap().values, extra[1].values, "{ext}");
        assert_eq!(f.get("classification").unwrap().values.dtype(), "uint8", "{ext}");
        let err = write_points_with(tmp(&format!("nan.{ext}")), &cloud, &[], WriteOptions::default()).unwrap_err();
        assert!(matches!(err, Error::NonFinite { index: 3, .. }), "{err}");
        assert!(!tmp(&format!("nan.{ext}")).exists());
    }
    // npy and bin hold plain arrays: no named fields.
    for ext in ["npy", "bin"] {
        let err = write_points_with(tmp(&format!("lab.{ext}")), &valid, &extra, WriteOptions::default()).unwrap_err();
        assert!(err.to_string().contains(".pcd, .ply or .las"), "{err}");
    }
    // An organised npy keeps its shape too.
    let path = tmp("org.npy");
    write_points(&path, &cloud, WriteOptions { double: true, ..WriteOptions::default() }).unwrap();
    let back = read_points(&path).unwrap();
    assert_eq!((back.shape, back.len(), back.invalid_count()), (Some([4, 8]), 32, 4));
}

#[cfg(feature = "las")]
#[test]
fn las_intensity_convention_and_wide_clouds() {
    // Raw counts (anything above 1) are stored unscaled and read back as a
    // fraction of the 16-bit range.
    let counts = RawCloud::new(vec![[0.0; 3], [1.0; 3], [2.0; 3]], Some(vec![0.0, 255.0, 70000.0]));
    let path = tmp("counts.las");
    write_points(&path, &counts, WriteOptions::default()).unwrap();
    let back = read_points(&path).unwrap();
    assert_eq!(back.intensity, Some(vec![0.0, 255.0 / 65535.0, 1.0]));
    // Coordinates of 1e8 (a cloud 2e8 m wide) fit at a coarser scale.
    let wide = RawCloud::new(vec![[-1e8, 0.0, 1.0], [1e8, 5.0, 2.0]], None);
    let path = tmp("wide.laz");
    write_points(&path, &wide, WriteOptions::default()).unwrap();
    let back = read_points(&path).unwrap();
    for (a, b) in back.xyz.iter().zip(&wide.xyz) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() <= 0.05, "{a:?} vs {b:?}");
        }
    }
}

/// Regressions of issue 18: lying counts are errors, found before anything
/// is allocated for them, and in bounded time.
#[test]
fn r18_lying_headers_are_clear_errors() {
    let expect = |name: &str, bytes: &[u8], want: &str| {
        let path = tmp(name);
        std::fs::write(&path, bytes).unwrap();
        let t = std::time::Instant::now();
        let msg = names(read_points(&path).unwrap_err(), name);
        assert!(msg.contains(want), "{name}: {msg}");
        assert!(t.elapsed().as_secs_f64() < 2.0, "{name}: {:?}", t.elapsed());
    };
    let head = |count: &str, data: &str, points: u64| {
        format!(
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT {count}\nWIDTH {points}\nHEIGHT 1\nPOINTS {points}\nDATA {data}\n"
        )
    };
    for data in ["ascii", "binary", "binary_compressed"] {
        let mut b = head("1 1 0", data, 1).into_bytes();
        b.extend_from_slice(&[0u8; 24]);
        expect(&format!("count0-{data}.pcd"), &b, "COUNT 0");
        expect(
            &format!("countmax-{data}.pcd"),
            head("1 1 18446744073709551615", data, 1).as_bytes(),
            "COUNT 18446744073709551615",
        );
    }
    let text = "FIELDS x y z w\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1000000000000\nPOINTS 1\nDATA ascii\n1 2 3 4\n";
    expect("counthuge.pcd", text.as_bytes(), "truncated");
    // binary_compressed sizes that lie, and a tiny file claiming 10^8 points.
    let mut b = head("1 1 1", "binary_compressed", 100_000_000).into_bytes();
    b.extend_from_slice(&16u32.to_le_bytes());
    b.extend_from_slice(&1_200_000_000u32.to_le_bytes());
    b.extend_from_slice(&[0u8; 16]);
    expect("lzfbomb.pcd", &b, "cannot expand");
    for data in ["ascii", "binary"] {
        expect(&format!("points-{data}.pcd"), head("1 1 1", data, 100_000_000).as_bytes(), "truncated");
    }
    // PLY: 10^18 rows of nothing before the vertices.
    let ply = b"ply\nformat binary_little_endian 1.0\nelement junk 1000000000000000000\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0\0\0\0\0\0\0\0\0";
    let path = tmp("junk.ply");
    std::fs::write(&path, ply).unwrap();
    let t = std::time::Instant::now();
    assert_eq!(read_points(&path).unwrap().len(), 1);
    assert!(t.elapsed().as_secs_f64() < 1.0);
    let ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    expect("vertices.ply", ply, "truncated");
    // npy: a transposed-looking (3, N) array.
    let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 100), }";
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    b.extend_from_slice(header.as_bytes());
    b.extend_from_slice(&[0u8; 1200]);
    expect("t.npy", &b, "looks transposed");
    #[cfg(feature = "las")]
    {
        let path = tmp("count.las");
        write_points(&path, &sample(true), WriteOptions::default()).unwrap();
        let mut b = std::fs::read(&path).unwrap();
        b[107..111].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        expect("count.las", &b, "truncated");
        let path = tmp("count.laz");
        write_points(&path, &sample(true), WriteOptions::default()).unwrap();
        let mut b = std::fs::read(&path).unwrap();
        b[107..111].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        let path = tmp("count2.laz");
        std::fs::write(&path, &b).unwrap();
        assert!(read_points(&path).is_err());
    }
}

/// Regressions of issue 18: writers refuse what they cannot store.
#[test]
fn r18_writers_refuse_values_past_float32() {
    let cloud = RawCloud::new(vec![[1.0, 2.0, 3.0], [1e39, 0.0, 0.0]], None);
    for ext in ["pcd", "ply", "npy", "bin"] {
        let path = tmp(&format!("big.{ext}"));
        let msg = write_points(&path, &cloud, WriteOptions::default()).unwrap_err().to_string();
        assert!(msg.contains("does not fit float32") && msg.contains("point 1"), "{ext}: {msg}");
        assert!(!path.exists());
        if ext != "bin" {
            write_points(&path, &cloud, WriteOptions { double: true, ..WriteOptions::default() }).unwrap();
            assert_eq!(read_points(&path).unwrap().xyz[1][0], 1e39, "{ext}");
        }
    }
}

#[test]
fn bin_refuses_invalid_rows_by_name() {
    let cloud = RawCloud::new(vec![[1.0, 2.0, 3.0], [f64::NAN, 0.0, 0.0]], None);
    let path = tmp("nan.bin");
    let err = write_points(&path, &cloud, WriteOptions::default()).unwrap_err();
    assert!(matches!(err, Error::NonFinite { index: 1, .. }) && err.to_string().contains("nan.bin"), "{err}");
    assert!(!path.exists());
}

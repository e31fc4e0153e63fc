//! Point-cloud file formats: round trips and clear errors on bad input.

use std::path::{Path, PathBuf};

use ptseg_rs::Error;
use ptseg_rs::{parse_npy, parse_pcd, parse_ply, read_points, write_points, RawCloud, WriteOptions};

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
    RawCloud { xyz, intensity: i, skipped: 0 }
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
    let mut cloud = sample(true);
    // LAS intensity is a raw 16-bit count.
    cloud.intensity = Some((0..cloud.len()).map(|k| (k * 100) as f32).collect());
    for ext in ["las", "laz"] {
        let path = tmp(&format!("rt.{ext}"));
        write_points(&path, &cloud, WriteOptions::default()).unwrap();
        let back = read_points(&path).unwrap();
        assert_eq!(back.len(), cloud.len(), "{ext}");
        assert_eq!(back.intensity, cloud.intensity, "{ext}");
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
    assert_eq!(c.xyz, vec![[1.0, 2.0, 3.0], [7.0, 8.0, 9.0]]);
    assert_eq!(c.skipped, 1);
    assert!(c.intensity.is_none());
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

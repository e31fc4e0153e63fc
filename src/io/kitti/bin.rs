//! Velodyne `.bin` scans: `N x 4` little-endian `f32` (x, y, z, reflectance).

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::cloud::{PointCloud, FIELDS};
use crate::error::{Error, Result};

/// Bytes per point in a `.bin`: four `f32`.
pub const POINT_BYTES: usize = FIELDS * 4;

/// Reads a velodyne `.bin` scan.
///
/// The file is read straight into the buffer that becomes the cloud (and,
/// from Python, the numpy array), so a 2 MB scan is never copied in memory.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::Parse`] when its size
/// is not a multiple of 16 bytes, [`Error::NonFinite`] (naming the file and
/// the point) when it holds a NaN or infinity.
pub fn read_bin(path: impl AsRef<Path>) -> Result<PointCloud> {
    let path = path.as_ref();
    let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
    let size = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let size =
        usize::try_from(size).map_err(|_| Error::parse(path, None, format!("file of {size} bytes is too large")))?;
    check_size(size, path)?;
    // Reserved fallibly: a huge (say sparse) file is an error, not an abort.
    let mut data: Vec<f32> = crate::io::formats::try_vec(size / 4, path, "the points")?;
    data.resize(size / 4, 0.0);
    // SAFETY: the byte view covers exactly the Vec's initialised storage, u8
    // has no alignment requirement, and every bit pattern is a valid f32, so
    // whatever the read writes leaves `data` valid.
    let bytes = unsafe { std::slice::from_raw_parts_mut(data.as_mut_ptr().cast::<u8>(), data.len() * 4) };
    file.read_exact(bytes).map_err(|e| Error::io(path, e))?;
    // The size came from metadata: a file that grew meanwhile would be cut
    // short without this check.
    let mut probe = [0u8; 1];
    if file.read(&mut probe).map_err(|e| Error::io(path, e))? != 0 {
        return Err(Error::parse(path, None, "file grew while it was being read"));
    }
    from_le_in_place(&mut data);
    PointCloud::from_flat(data, &path.display().to_string())
}

/// Reads a scan from an in-memory `.bin` image (e.g. a file fetched over the
/// network). `what` names the source in errors, e.g. `"<buffer>"`.
pub fn read_bin_bytes(bytes: &[u8], what: &str) -> Result<PointCloud> {
    check_size(bytes.len(), Path::new(what))?;
    let data: Vec<f32> = bytes.as_chunks::<4>().0.iter().map(|b| f32::from_le_bytes(*b)).collect();
    PointCloud::from_flat(data, what)
}

/// The `.bin` image of a cloud: what [`write_bin`] writes.
pub fn bin_bytes(cloud: &PointCloud) -> Vec<u8> {
    let flat = cloud.as_flat();
    let mut out = Vec::with_capacity(flat.len() * 4);
    for v in flat {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Writes a cloud as a velodyne `.bin`, byte-identical to the file it was
/// read from. The file is replaced atomically (a temporary file in the same folder, synced, then renamed).
pub fn write_bin(path: impl AsRef<Path>, cloud: &PointCloud) -> Result<()> {
    crate::io::atomic::write_atomic(path.as_ref(), &bin_bytes(cloud))
}

fn check_size(size: usize, path: &Path) -> Result<()> {
    if !size.is_multiple_of(POINT_BYTES) {
        return Err(Error::parse(
            path,
            None,
            format!(
                "size {size} bytes is not a multiple of {POINT_BYTES} (x, y, z, reflectance as float32); \
                 the file is truncated or not a velodyne scan"
            ),
        ));
    }
    Ok(())
}

fn from_le_in_place(data: &mut [f32]) {
    if cfg!(target_endian = "big") {
        for v in data {
            *v = f32::from_bits(u32::from_le(v.to_bits()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_round_trip() {
        let cloud = PointCloud::from_flat(vec![1.0, -2.5, 3.25, 0.5, 0.0, -0.0, 1e-30, 0.99], "c").unwrap();
        let bytes = bin_bytes(&cloud);
        assert_eq!(bytes.len(), 32);
        let back = read_bin_bytes(&bytes, "<buffer>").unwrap();
        assert_eq!(bin_bytes(&back), bytes);
    }

    #[test]
    fn ragged_buffer_names_size() {
        let err = read_bin_bytes(&[0u8; 20], "<buffer>").unwrap_err();
        assert!(matches!(err, Error::Parse { .. }), "{err}");
        assert!(err.to_string().contains("<buffer>") && err.to_string().contains("20 bytes"), "{err}");
    }
}

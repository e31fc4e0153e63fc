//! The paper's worst-case evaluation (Eq. 11).

use std::collections::HashMap;

use super::{instance_of, GtObject};
use crate::error::Result;

/// The worst-case IoU of one frame (Eq. 11, before averaging over frames):
/// the smallest, over predicted segments, of the segment's best IoU with a
/// ground-truth segment. Ground-truth segments are the objects' point sets
/// (points of several boxes count for none); `None` when there is no
/// segment.
pub fn worst_case_iou(labels: &[u32], gt: &[GtObject]) -> Result<Option<f64>> {
    let inst = instance_of(gt, labels.len())?;
    let mut seg: HashMap<u32, (usize, Vec<(u32, usize)>)> = HashMap::new();
    for (p, &l) in labels.iter().enumerate() {
        let e = seg.entry(l).or_default();
        e.0 += 1;
        let i = inst[p];
        if i >= 0 {
            match e.1.iter_mut().find(|x| x.0 == i as u32) {
                Some(x) => x.1 += 1,
                None => e.1.push((i as u32, 1)),
            }
        }
    }
    let mut object_size = vec![0usize; gt.len()];
    for &i in inst.iter().filter(|&&i| i >= 0) {
        object_size[i as usize] += 1;
    }
    Ok(seg
        .values()
        .map(|(size, per)| {
            per.iter().map(|&(k, c)| c as f64 / (size + object_size[k as usize] - c) as f64).fold(0.0, f64::max)
        })
        .reduce(f64::min))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::tests::gt;

    #[test]
    fn takes_the_worst_segment() {
        let objs = [gt("Car", &[0, 1, 2, 3]), gt("Car", &[4, 5])];
        // Segment 0 = {0,1}: IoU 0.5; segment 1 = {2,3,4,5}: best IoU 0.5.
        assert_eq!(worst_case_iou(&[0, 0, 1, 1, 1, 1], &objs).unwrap(), Some(0.5));
        assert_eq!(worst_case_iou(&[0, 0, 0, 0, 1, 1], &objs).unwrap(), Some(1.0));
        assert_eq!(worst_case_iou(&[], &[]).unwrap(), None);
    }
}

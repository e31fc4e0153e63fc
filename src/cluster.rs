//! Euclidean clustering: connected components of the graph "distance <= eps".
//!
//! Boundary convention: two points are joined when their distance, computed
//! in f64 from the f32 coordinates, is at most `eps` (`<=`, as scikit-learn's
//! DBSCAN and Open3D do). Squared distances are compared, so points exactly
//! eps apart on a grid are joined exactly.

use std::collections::HashMap;

/// Component label per point, numbered `0..k` in order of each component's
/// first point, so the labelling is canonical and deterministic.
pub fn euclidean_clusters(xyz: &[[f32; 3]], eps: f32) -> Vec<u32> {
    let eps2 = (eps as f64) * (eps as f64);
    let inv = 1.0 / eps as f64;
    let cell = |p: &[f32; 3]| {
        [(p[0] as f64 * inv).floor() as i64, (p[1] as f64 * inv).floor() as i64, (p[2] as f64 * inv).floor() as i64]
    };
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (i, p) in xyz.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i as u32);
    }
    let mut uf = UnionFind::new(xyz.len());
    for (i, p) in xyz.iter().enumerate() {
        let c = cell(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(bucket) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &j in bucket {
                            if (j as usize) > i && dist2(p, &xyz[j as usize]) <= eps2 {
                                uf.union(i as u32, j);
                            }
                        }
                    }
                }
            }
        }
    }
    uf.labels()
}

/// O(n²) reference: every pair is tested. The oracle for tests.
pub fn brute_force_clusters(xyz: &[[f32; 3]], eps: f32) -> Vec<u32> {
    let eps2 = (eps as f64) * (eps as f64);
    let mut uf = UnionFind::new(xyz.len());
    for i in 0..xyz.len() {
        for j in i + 1..xyz.len() {
            if dist2(&xyz[i], &xyz[j]) <= eps2 {
                uf.union(i as u32, j as u32);
            }
        }
    }
    uf.labels()
}

/// Squared distance in f64 (exact for the differences of f32 values).
pub fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f64 {
    let dx = a[0] as f64 - b[0] as f64;
    let dy = a[1] as f64 - b[1] as f64;
    let dz = a[2] as f64 - b[2] as f64;
    dx * dx + dy * dy + dz * dz
}

/// Disjoint sets with path halving and union by size.
#[derive(Debug, Clone)]
pub struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    /// `n` singletons.
    pub fn new(n: usize) -> Self {
        UnionFind { parent: (0..n as u32).collect(), size: vec![1; n] }
    }

    /// The representative of `x`'s set.
    pub fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let gp = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = gp;
            x = gp;
        }
        x
    }

    /// Joins the sets of `a` and `b`; true when they were apart.
    pub fn union(&mut self, a: u32, b: u32) -> bool {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        if self.size[ra as usize] < self.size[rb as usize] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb as usize] = ra;
        self.size[ra as usize] += self.size[rb as usize];
        true
    }

    /// Canonical labels: sets numbered in order of their smallest element.
    pub fn labels(&mut self) -> Vec<u32> {
        let n = self.parent.len();
        let mut label_of_root = vec![u32::MAX; n];
        let mut next = 0u32;
        let mut out = Vec::with_capacity(n);
        for i in 0..n as u32 {
            let r = self.find(i) as usize;
            if label_of_root[r] == u32::MAX {
                label_of_root[r] = next;
                next += 1;
            }
            out.push(label_of_root[r]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundary_is_inclusive() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.5, 0.0, 0.0]];
        assert_eq!(euclidean_clusters(&pts, 1.0), vec![0, 0, 1]);
        assert_eq!(brute_force_clusters(&pts, 1.0), vec![0, 0, 1]);
        assert_eq!(euclidean_clusters(&pts, 1.5), vec![0, 0, 0]);
    }

    #[test]
    fn grid_matches_brute_force() {
        let mut rng = crate::Rng::new(3);
        let pts: Vec<[f32; 3]> =
            (0..400).map(|_| [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0), rng.uniform(-1.0, 1.0)]).collect();
        for eps in [0.1, 0.3, 0.7, 2.0] {
            assert_eq!(euclidean_clusters(&pts, eps), brute_force_clusters(&pts, eps), "eps {eps}");
        }
    }
}

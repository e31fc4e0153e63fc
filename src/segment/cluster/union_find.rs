//! Disjoint sets over `u32` elements, the connectivity structure of every
//! clustering pass.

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

    /// Number of elements.
    pub(crate) fn len(&self) -> usize {
        self.parent.len()
    }

    /// The representative of `x`'s set.
    #[inline]
    pub fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let gp = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = gp;
            x = gp;
        }
        x
    }

    /// [`UnionFind::find`] without bounds checks, for the grid's hot scan.
    ///
    /// # Safety
    ///
    /// `x` must be below the number of elements.
    #[inline]
    pub(crate) unsafe fn find_unchecked(&mut self, mut x: u32) -> u32 {
        debug_assert!((x as usize) < self.parent.len());
        // SAFETY: every parent is an element, so below `len` like `x`.
        unsafe {
            while *self.parent.get_unchecked(x as usize) != x {
                let gp = *self.parent.get_unchecked(*self.parent.get_unchecked(x as usize) as usize);
                *self.parent.get_unchecked_mut(x as usize) = gp;
                x = gp;
            }
        }
        x
    }

    /// Joins the sets of `a` and `b`; true when they were apart.
    #[inline]
    pub fn union(&mut self, a: u32, b: u32) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        self.union_roots(ra, rb)
    }

    /// Joins two sets given by their representatives (as [`UnionFind::find`]
    /// returned them); true when they were apart.
    #[inline]
    pub fn union_roots(&mut self, mut ra: u32, mut rb: u32) -> bool {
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

    /// Links every element straight to its representative.
    pub fn flatten(&mut self) {
        for x in 0..self.parent.len() as u32 {
            let r = self.find(x);
            self.parent[x as usize] = r;
        }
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

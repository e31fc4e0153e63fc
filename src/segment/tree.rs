//! The segment tree as an arena: one permutation of point indices in which
//! every node is a contiguous range.
//!
//! A node's children split its range into consecutive sub-ranges, so a node's
//! points are `order[start..end]` with no per-node allocation, and any
//! vertex cut of the forest is a partition of the points.

use crate::error::{Error, Result};

/// Index of a node in a [`Tree`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The index as `usize`.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One node: a segment candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Node {
    /// First position of the node's points in [`Tree::order`].
    pub start: u32,
    /// One past the last position.
    pub end: u32,
    /// The parent, `None` for a root.
    pub parent: Option<NodeId>,
    /// First hierarchy level (index into the eps list) at which this point
    /// set is a component.
    pub first_level: u8,
    /// Last level at which the point set is still the same component; a
    /// node spanning several levels is one candidate, scored once.
    pub last_level: u8,
}

impl Node {
    /// Number of points.
    pub fn len(&self) -> usize {
        (self.end - self.start) as usize
    }

    /// True for a node without point (never produced by the library).
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }
}

/// A forest of nested segments over `order.len()` points.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    order: Vec<u32>,
    nodes: Vec<Node>,
    child_offsets: Vec<u32>,
    child_list: Vec<NodeId>,
    roots: Vec<NodeId>,
}

impl Tree {
    /// Builds a tree from its parts and checks every invariant the searches
    /// rely on: `order` is a permutation of `0..order.len()`; parents come
    /// before their children; the roots' ranges tile `0..order.len()`; each
    /// node's children tile its range exactly; levels increase downwards.
    pub fn from_parts(order: Vec<u32>, nodes: Vec<Node>) -> Result<Tree> {
        let n = order.len();
        let bad = |m: String| Err(Error::invalid("tree", m));
        let mut seen = vec![false; n];
        for &i in &order {
            match seen.get_mut(i as usize) {
                Some(s) if !*s => *s = true,
                _ => return bad(format!("order is not a permutation of 0..{n} (index {i})")),
            }
        }
        let mut child_count = vec![0u32; nodes.len() + 1];
        let mut roots = Vec::new();
        for (k, node) in nodes.iter().enumerate() {
            if node.start >= node.end || node.end as usize > n {
                return bad(format!("node {k} has range {}..{} outside 0..{n} or empty", node.start, node.end));
            }
            if node.first_level > node.last_level {
                return bad(format!("node {k} has first_level > last_level"));
            }
            match node.parent {
                None => roots.push(NodeId(k as u32)),
                Some(p) if p.index() < k => {
                    let pn = &nodes[p.index()];
                    if node.start < pn.start || node.end > pn.end {
                        return bad(format!("node {k} is not inside its parent {}", p.0));
                    }
                    if node.first_level != pn.last_level + 1 {
                        return bad(format!(
                            "node {k} starts at level {} but its parent ends at level {}",
                            node.first_level, pn.last_level
                        ));
                    }
                    child_count[p.index()] += 1;
                }
                Some(p) => return bad(format!("node {k} has parent {} that does not come before it", p.0)),
            }
        }
        let mut child_offsets = Vec::with_capacity(nodes.len() + 1);
        let mut acc = 0u32;
        for c in &child_count[..nodes.len()] {
            child_offsets.push(acc);
            acc += c;
        }
        child_offsets.push(acc);
        let mut fill = child_offsets.clone();
        let mut child_list = vec![NodeId(0); acc as usize];
        for (k, node) in nodes.iter().enumerate() {
            if let Some(p) = node.parent {
                child_list[fill[p.index()] as usize] = NodeId(k as u32);
                fill[p.index()] += 1;
            }
        }
        let mut tree = Tree { order, nodes, child_offsets, child_list, roots };
        tree.sort_children_by_start();
        tree.check_tiling()?;
        Ok(tree)
    }

    fn sort_children_by_start(&mut self) {
        let nodes = &self.nodes;
        self.roots.sort_by_key(|r| nodes[r.index()].start);
        for w in self.child_offsets.windows(2) {
            self.child_list[w[0] as usize..w[1] as usize].sort_by_key(|c| nodes[c.index()].start);
        }
    }

    fn check_tiling(&self) -> Result<()> {
        let tiles = |ids: &[NodeId], start: u32, end: u32| {
            let mut at = start;
            for c in ids {
                let c = &self.nodes[c.index()];
                if c.start != at {
                    return false;
                }
                at = c.end;
            }
            at == end
        };
        if !tiles(&self.roots, 0, self.order.len() as u32) {
            return Err(Error::invalid("tree", "the roots do not tile the point order"));
        }
        for (k, node) in self.nodes.iter().enumerate() {
            let kids = self.children(NodeId(k as u32));
            if !kids.is_empty() && !tiles(kids, node.start, node.end) {
                return Err(Error::invalid("tree", format!("the children of node {k} do not tile its range")));
            }
        }
        Ok(())
    }

    /// Number of points.
    pub fn num_points(&self) -> usize {
        self.order.len()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the tree has no node (an empty cloud).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The permutation of point indices.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// All nodes; parents come before their children.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// One node.
    pub fn node(&self, id: NodeId) -> &Node {
        &self.nodes[id.index()]
    }

    /// The roots, ordered by their position in [`Tree::order`].
    pub fn roots(&self) -> &[NodeId] {
        &self.roots
    }

    /// The children of `id`, ordered by position.
    pub fn children(&self, id: NodeId) -> &[NodeId] {
        let a = self.child_offsets[id.index()] as usize;
        let b = self.child_offsets[id.index() + 1] as usize;
        &self.child_list[a..b]
    }

    /// True when `id` has no children.
    pub fn is_leaf(&self, id: NodeId) -> bool {
        self.children(id).is_empty()
    }

    /// The point indices of `id` (a slice of [`Tree::order`]).
    pub fn points(&self, id: NodeId) -> &[u32] {
        let n = self.node(id);
        &self.order[n.start as usize..n.end as usize]
    }

    /// Node ids with every node after its parent (the arena order).
    pub fn ids(&self) -> impl DoubleEndedIterator<Item = NodeId> + ExactSizeIterator {
        (0..self.nodes.len() as u32).map(NodeId)
    }

    /// Number of levels (`max last_level + 1`), 0 for an empty tree.
    pub fn num_levels(&self) -> usize {
        self.nodes.iter().map(|n| n.last_level as usize + 1).max().unwrap_or(0)
    }

    /// Per-point labels of the components at `level`: each point gets the id
    /// of the node covering that level.
    pub fn labels_at_level(&self, level: u8) -> Vec<u32> {
        let mut labels = vec![u32::MAX; self.order.len()];
        for (k, node) in self.nodes.iter().enumerate() {
            let covers = node.first_level <= level && level <= node.last_level;
            let leaf_above = node.last_level < level && self.is_leaf(NodeId(k as u32));
            if covers || leaf_above {
                for &p in &self.order[node.start as usize..node.end as usize] {
                    labels[p as usize] = k as u32;
                }
            }
        }
        labels
    }
}

impl Tree {
    /// Builds the tree from per-level component labels, `levels[k][i]` being
    /// point `i`'s component at level `k` (any `u32` below `n`); each level must
    /// refine the previous one.
    ///
    /// The order lists the finest components in lexicographic order of their
    /// labels at all levels (coarsest first), each component's points in index
    /// order, so it is a deterministic function of the partitions. It costs
    /// O(n * levels): one counting sort of the points by finest label, then
    /// stable counting sorts of the finest components by each coarser label.
    pub fn from_partitions(n: usize, levels: &[Vec<u32>]) -> Result<Tree> {
        for (k, l) in levels.iter().enumerate() {
            if l.len() != n {
                return Err(Error::invalid("levels", format!("level {k} has {} labels for {n} points", l.len())));
            }
            if let Some(&bad) = l.iter().find(|&&v| v as usize >= n) {
                return Err(Error::invalid("levels", format!("level {k} has label {bad}, expected labels below {n}")));
            }
        }
        if levels.is_empty() {
            return if n == 0 {
                Tree::from_parts(Vec::new(), Vec::new())
            } else {
                Err(Error::invalid("levels", "expected at least one level for a non-empty cloud"))
            };
        }
        let groups = Groups::new(&levels[levels.len() - 1]);
        for k in 0..levels.len() - 1 {
            let l = &levels[k];
            if (0..n).any(|i| l[i] != l[groups.rep[levels[levels.len() - 1][i] as usize] as usize]) {
                return Err(Error::invalid("levels", format!("level {} does not refine level {k}", k + 1)));
            }
        }
        let coarse: Vec<Vec<u32>> = levels[..levels.len() - 1]
            .iter()
            .map(|l| groups.rep.iter().map(|&r| if r == u32::MAX { 0 } else { l[r as usize] }).collect())
            .collect();
        groups.into_tree(&coarse)
    }
}

/// The points grouped by finest label.
pub(crate) struct Groups {
    /// Points sorted by finest label (stable).
    points: Vec<u32>,
    /// `points[offset[g]..offset[g + 1]]` are group `g`'s points.
    offset: Vec<u32>,
    /// First point of each group (`u32::MAX` for an unused label).
    rep: Vec<u32>,
}

impl Groups {
    pub(crate) fn new(fine: &[u32]) -> Groups {
        let g = fine.iter().max().map_or(0, |&m| m as usize + 1);
        let mut offset = vec![0u32; g + 1];
        for &l in fine {
            offset[l as usize + 1] += 1;
        }
        for k in 1..=g {
            offset[k] += offset[k - 1];
        }
        let mut fill = offset.clone();
        let mut points = vec![0u32; fine.len()];
        let mut rep = vec![u32::MAX; g];
        for (i, &l) in fine.iter().enumerate() {
            let at = &mut fill[l as usize];
            points[*at as usize] = i as u32;
            if rep[l as usize] == u32::MAX {
                rep[l as usize] = i as u32;
            }
            *at += 1;
        }
        Groups { points, offset, rep }
    }

    /// The tree, given each group's label at every coarser level
    /// (`coarse[k][g]`, coarsest first).
    pub(crate) fn into_tree(self, coarse: &[Vec<u32>]) -> Result<Tree> {
        let n = self.points.len();
        let used: Vec<u32> = (0..self.rep.len() as u32).filter(|&g| self.rep[g as usize] != u32::MAX).collect();
        // LSD: stable counting sorts by the coarser levels, finest first, give
        // the lexicographic order (level 0 most significant).
        let mut seq = used;
        let mut tmp = vec![0u32; seq.len()];
        for l in coarse.iter().rev() {
            let key = |g: u32| l[g as usize] as usize;
            let range = seq.iter().map(|&g| key(g)).max().map_or(0, |m| m + 1);
            let mut count = vec![0u32; range + 1];
            for &g in &seq {
                count[key(g) + 1] += 1;
            }
            for k in 1..=range {
                count[k] += count[k - 1];
            }
            for &g in &seq {
                let at = &mut count[key(g)];
                tmp[*at as usize] = g;
                *at += 1;
            }
            std::mem::swap(&mut seq, &mut tmp);
        }

        let mut order = Vec::with_capacity(n);
        let mut start = Vec::with_capacity(seq.len() + 1);
        for &g in &seq {
            start.push(order.len() as u32);
            order.extend_from_slice(
                &self.points[self.offset[g as usize] as usize..self.offset[g as usize + 1] as usize],
            );
        }
        start.push(n as u32);

        let mut nodes: Vec<Node> = Vec::new();
        // (end, node) of the previous level's runs, in position order.
        let mut prev: Vec<(u32, u32)> = Vec::new();
        let mut cur: Vec<(u32, u32)> = Vec::new();
        for k in 0..=coarse.len() {
            cur.clear();
            let label = |s: usize| if k < coarse.len() { coarse[k][seq[s] as usize] } else { seq[s] };
            let mut p = 0usize;
            let mut s = 0usize;
            while s < seq.len() {
                let mut e = s + 1;
                while e < seq.len() && label(e) == label(s) {
                    e += 1;
                }
                let (rs, re) = (start[s], start[e]);
                if k == 0 {
                    cur.push((re, push(&mut nodes, rs, re, None, 0)));
                } else {
                    while prev[p].0 <= rs {
                        p += 1;
                    }
                    let (pe, pid) = prev[p];
                    let ps = nodes[pid as usize].start;
                    if ps == rs && pe == re {
                        nodes[pid as usize].last_level = k as u8;
                        cur.push((re, pid));
                    } else {
                        cur.push((re, push(&mut nodes, rs, re, Some(NodeId(pid)), k as u8)));
                    }
                }
                s = e;
            }
            std::mem::swap(&mut prev, &mut cur);
        }
        Tree::from_parts(order, nodes)
    }
}

fn push(nodes: &mut Vec<Node>, start: u32, end: u32, parent: Option<NodeId>, level: u8) -> u32 {
    nodes.push(Node { start, end, parent, first_level: level, last_level: level });
    (nodes.len() - 1) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(start: u32, end: u32, parent: Option<u32>, lv: (u8, u8)) -> Node {
        Node { start, end, parent: parent.map(NodeId), first_level: lv.0, last_level: lv.1 }
    }

    #[test]
    fn builds_and_validates() {
        let t = Tree::from_parts(
            vec![2, 0, 1, 3],
            vec![
                node(0, 3, None, (0, 0)),
                node(3, 4, None, (0, 1)),
                node(1, 3, Some(0), (1, 1)),
                node(0, 1, Some(0), (1, 1)),
            ],
        )
        .unwrap();
        assert_eq!(t.children(NodeId(0)), &[NodeId(3), NodeId(2)]);
        assert_eq!(t.points(NodeId(2)), &[0, 1]);
        assert_eq!(t.labels_at_level(1), vec![2, 2, 3, 1]);
        assert_eq!(t.labels_at_level(0), vec![0, 0, 0, 1]);
        let gap = Tree::from_parts(vec![0, 1, 2], vec![node(0, 3, None, (0, 0)), node(0, 1, Some(0), (1, 1))]);
        assert!(gap.is_err());
        assert!(Tree::from_parts(vec![0, 0], vec![node(0, 2, None, (0, 0))]).is_err());
    }
}

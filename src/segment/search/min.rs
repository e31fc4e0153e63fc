//! Worst-case search: Algorithm 1 (OptMinSeg) with its early exit, able to
//! ask for scores lazily in batches.
//!
//! At a node `C` the optimum is `F(C) = max(f(C), min_i F(C_i))`, the split
//! chosen only when `min_i F(C_i) > f(C)` (ties keep `C`). The early exit
//! returns `{C}` as soon as one child has `F(C_i) <= f(C)`; the rest of the
//! children are then never visited, nor scored.
//!
//! **Visiting order.** Children are visited in ascending order of their own
//! score. Since `F(C_i) >= f(C_i)`, only a child with `f(C_i) <= f(C)` can
//! trigger the exit, and the lowest-scored one is the likeliest; once the
//! next child scores above `f(C)`, no exit is possible and all remaining
//! children are certainly visited. Ordering needs all of `C`'s children
//! scored when `C` is expanded, which costs at most the siblings that a
//! position-order visit might have skipped, and puts them in one batch.
//!
//! **Batching.** The search runs in rounds. Each round walks from the roots
//! through finished subtrees (memoised) and collects every node whose score
//! is certainly needed next: the unscored roots, the children of each node
//! being expanded, and, where no exit is possible any more, the needs of all
//! remaining children at once. One scorer call per round.

use crate::error::{Error, Result};
use crate::segment::search::{check_len, collect_cut, Cut};
use crate::segment::tree::{NodeId, Tree};

/// What the worst-case search did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MinStats {
    /// Distinct nodes whose score was asked for.
    pub scored: usize,
    /// Nodes never scored: skipped by the early exit.
    pub pruned: usize,
    /// Scorer calls (rounds that asked for at least one score).
    pub batches: usize,
}

#[derive(Clone, Copy)]
struct Done {
    value: f32,
    split: bool,
}

enum Step {
    Done(f32),
    Blocked,
}

struct Engine<'a> {
    tree: &'a Tree,
    score: Vec<f32>,
    known: Vec<bool>,
    done: Vec<Option<Done>>,
    /// Scores available without asking (the eager API); requests are then
    /// answered on the spot and the search finishes in one round.
    ready: Option<&'a [f32]>,
    need: Vec<NodeId>,
    needed: Vec<bool>,
    scored: usize,
}

impl<'a> Engine<'a> {
    fn new(tree: &'a Tree, ready: Option<&'a [f32]>) -> Self {
        let n = tree.len();
        Engine {
            tree,
            score: vec![f32::NAN; n],
            known: vec![false; n],
            done: vec![None; n],
            ready,
            need: Vec::new(),
            needed: vec![false; n],
            scored: 0,
        }
    }

    /// True when `c`'s score is known (fetching it from `ready` if there).
    fn have(&mut self, c: NodeId) -> bool {
        let i = c.index();
        if self.known[i] {
            return true;
        }
        if let Some(r) = self.ready {
            self.score[i] = r[i];
            self.known[i] = true;
            self.scored += 1;
            return true;
        }
        if !self.needed[i] {
            self.needed[i] = true;
            self.need.push(c);
        }
        false
    }

    fn visit(&mut self, c: NodeId) -> Step {
        if let Some(d) = self.done[c.index()] {
            return Step::Done(d.value);
        }
        if !self.have(c) {
            return Step::Blocked;
        }
        let fc = self.score[c.index()];
        let tree = self.tree;
        let kids = tree.children(c);
        if kids.is_empty() {
            self.done[c.index()] = Some(Done { value: fc, split: false });
            return Step::Done(fc);
        }
        let mut missing = false;
        for &k in kids {
            missing |= !self.have(k);
        }
        if missing {
            return Step::Blocked;
        }
        let mut sorted = kids.to_vec();
        // Position breaks ties so the visit (and the batches) are reproducible.
        sorted.sort_by(|a, b| self.score[a.index()].total_cmp(&self.score[b.index()]).then(a.cmp(b)));
        let mut fine = f32::INFINITY;
        let mut blocked = false;
        for k in sorted {
            match self.visit(k) {
                Step::Done(fk) if fk <= fc => {
                    self.done[c.index()] = Some(Done { value: fc, split: false });
                    return Step::Done(fc);
                }
                Step::Done(fk) => fine = fine.min(fk),
                Step::Blocked => {
                    blocked = true;
                    // This child may still trigger the exit: later ones may
                    // never be needed, so ask for nothing more here.
                    if self.score[k.index()] <= fc {
                        break;
                    }
                }
            }
        }
        if blocked {
            return Step::Blocked;
        }
        self.done[c.index()] = Some(Done { value: fine, split: true });
        Step::Done(fine)
    }

    /// One round over all roots; the nodes to score next (empty when done).
    fn round(&mut self) -> Vec<NodeId> {
        let tree = self.tree;
        for &r in tree.roots() {
            let _ = self.visit(r);
        }
        for c in &self.need {
            self.needed[c.index()] = false;
        }
        std::mem::take(&mut self.need)
    }

    fn finish(self, batches: usize) -> (Cut, Vec<f32>, MinStats) {
        let tree = self.tree;
        let split: Vec<bool> = self.done.iter().map(|d| d.is_some_and(|d| d.split)).collect();
        let value = tree
            .roots()
            .iter()
            .map(|r| self.done[r.index()].map_or(f32::NAN, |d| d.value) as f64)
            .fold(None, |acc: Option<f64>, v| Some(acc.map_or(v, |a| a.min(v))))
            .unwrap_or(0.0);
        let stats = MinStats { scored: self.scored, pruned: tree.len() - self.scored, batches };
        (Cut { nodes: collect_cut(tree, &split), value }, self.score, stats)
    }
}

/// Algorithm 1 with every score known up front; the stats say how many
/// nodes the early exit skipped (what a lazy scorer would have saved).
pub fn search_min(tree: &Tree, scores: &[f32]) -> Result<(Cut, MinStats)> {
    check_len(tree, scores)?;
    let mut e = Engine::new(tree, Some(scores));
    let left = e.round();
    debug_assert!(left.is_empty());
    let (cut, _, stats) = e.finish(0);
    Ok((cut, stats))
}

/// Algorithm 1, asking `scorer` for scores in batches (see the module docs);
/// `scorer` gets distinct node ids never asked before and returns one score
/// per id, in order. Returns the cut, every node's score (NaN where never
/// scored) and the stats. The scorer's errors are passed through.
pub fn search_min_lazy(
    tree: &Tree,
    scorer: &mut dyn FnMut(&[NodeId]) -> Result<Vec<f32>>,
) -> Result<(Cut, Vec<f32>, MinStats)> {
    let mut e = Engine::new(tree, None);
    let mut batches = 0;
    loop {
        let need = e.round();
        if need.is_empty() {
            break;
        }
        let got = scorer(&need)?;
        if got.len() != need.len() {
            return Err(Error::Scorer(format!("expected {} scores, got {}", need.len(), got.len())));
        }
        for (c, s) in need.iter().zip(got) {
            if s.is_nan() {
                return Err(Error::Scorer(format!("score of node {} is NaN", c.0)));
            }
            e.score[c.index()] = s;
            e.known[c.index()] = true;
        }
        e.scored += need.len();
        batches += 1;
    }
    Ok(e.finish(batches))
}

/// The same optimum without the early exit: a bottom-up pass over every
/// node. A reference for tests and for measuring what the exit saves.
pub fn search_min_unpruned(tree: &Tree, scores: &[f32]) -> Result<Cut> {
    check_len(tree, scores)?;
    let n = tree.len();
    let mut best = vec![0f32; n];
    let mut split = vec![false; n];
    for c in tree.ids().rev() {
        let fc = scores[c.index()];
        let kids = tree.children(c);
        let fine = kids.iter().map(|k| best[k.index()]).fold(f32::INFINITY, f32::min);
        if !kids.is_empty() && fine > fc {
            best[c.index()] = fine;
            split[c.index()] = true;
        } else {
            best[c.index()] = fc;
        }
    }
    let value = tree.roots().iter().map(|r| best[r.index()] as f64).reduce(f64::min).unwrap_or(0.0);
    Ok(Cut { nodes: collect_cut(tree, &split), value })
}

//! Local growth of one query's graph. When straight links cannot join a query's start or goal
//! to the roadmap, or join them to different components of it, two trees grow from the start
//! and the goal (RRT-Connect: extend one toward a random configuration, then pull the other
//! toward the new node) until the two sides meet, directly or through a roadmap component both
//! reach. The branches that make the connection become the query's local nodes and edges
//! (`graph::search::Local`); the roadmap itself is never changed, so the next query and a saved
//! file see the roadmap the user built.
//!
//! Every local edge is a straight motion validated by the roadmap's checker in its mode and
//! allowed by its work limit, exactly as a roadmap edge. The trees are seeded from the
//! roadmap's seed and the endpoints, so a query grows the same way every time.

use crate::collision::Checker;
use crate::graph::complex::Complex;
use crate::graph::search::Overlay;
use crate::hash::xxh64;
use crate::limits::Limits;
use crate::progress::Cancel;
use crate::rng::Rng;

/// How many tree nodes one query may add before it gives up (both trees together).
pub const LOCAL_GROWTH_NODES: usize = 2000;
/// Roadmap vertices a new tree node tries to link to (the nearest ones whose component the
/// tree does not reach yet).
const LINK_TRIES: usize = 3;
/// Nearest roadmap vertices considered for those tries.
const LINK_CANDIDATES: usize = 12;
/// Chance that an extension aims at a roadmap vertex the other side reaches.
const COMPONENT_BIAS: f64 = 0.2;
/// A blocked extension is retried at half the length down to 1/SHORTEST_STEP of the step.
const SHORTEST_STEP: f64 = 16.0;
/// Chance that an extension aims at the other tree's root instead of a random configuration.
const ROOT_BIAS: f64 = 0.1;

/// Extension attempts per node of the budget: blocked attempts count too, so a pocket too
/// narrow for any extension (or one the tree has filled) ends the growth.
const ATTEMPTS_PER_NODE: usize = 4;
/// Greedy shortcuts of a branch try at most this many later nodes from each node.
const SHORTCUT_TRIES: usize = 24;

/// What growth needs from the roadmap.
pub struct Context<'a> {
    pub checker: &'a Checker,
    pub complex: &'a Complex,
    pub limits: &'a Limits,
    pub seed: u64,
    /// Polled between extensions: a set flag ends the growth without a connection.
    pub cancel: Option<&'a Cancel>,
}

/// One tree: node 0 is its root (the start or the goal).
struct Tree {
    configs: Vec<f64>,
    parent: Vec<u32>,
    /// The roadmap vertex a node is joined to by a validated edge, and the edge's length.
    link: Vec<Option<(u32, f64)>>,
    /// Components of the roadmap this side reaches (the endpoint's own links included), sorted.
    comps: Vec<u32>,
}

impl Tree {
    fn new(root: &[f64], links: &[(u32, f64)], cx: &Complex) -> Self {
        let mut comps: Vec<u32> = links.iter().map(|&(v, _)| cx.component[v as usize]).collect();
        comps.sort_unstable();
        comps.dedup();
        Tree { configs: root.to_vec(), parent: vec![u32::MAX], link: vec![None], comps }
    }
    fn len(&self, dof: usize) -> usize {
        self.configs.len() / dof
    }
    fn config(&self, k: usize, dof: usize) -> &[f64] {
        &self.configs[k * dof..(k + 1) * dof]
    }
    fn nearest(&self, q: &[f64], cx: &Complex) -> (usize, f64) {
        let dof = cx.dof;
        (0..self.len(dof)).map(|k| (k, cx.space.distance(self.config(k, dof), q))).fold((0, f64::INFINITY), |best, x| if x.1 < best.1 { x } else { best })
    }
    fn reaches(&self, comp: u32) -> bool {
        self.comps.binary_search(&comp).is_ok()
    }
}

/// How the two sides were joined.
enum Joint {
    /// Tree nodes (start side, goal side) joined by a straight motion.
    Meet(usize, usize),
    /// Both sides reach this roadmap component.
    Through(u32),
}

/// The overlay, with local nodes and edges when its start and goal were not connected and a
/// local tree of at most `budget` nodes connects them; unchanged otherwise.
pub fn join_locally(ctx: &Context, ov: Overlay, budget: usize) -> Overlay {
    let cx = ctx.complex;
    let mut side_s = Tree::new(&ov.start, &ov.start_links, cx);
    let mut side_g = Tree::new(&ov.goal, &ov.goal_links, cx);
    if ov.direct.is_some() || common(&side_s, &side_g).is_some() || budget == 0 {
        return ov;
    }
    let mut grower = Grower { ctx, rng: Rng::new(ctx.seed ^ endpoints_hash(&ov), 0x6c6f63616c), scratch: ctx.checker.scratch(), budget };
    let Some(joint) = grower.grow(&mut side_s, &mut side_g) else { return ov };
    let (configs, edges) = branches(&mut grower, &ov, &side_s, &side_g, joint);
    ov.with_local(configs, edges, cx.dof)
}

fn endpoints_hash(ov: &Overlay) -> u64 {
    let bytes: Vec<u8> = ov.start.iter().chain(&ov.goal).flat_map(|x| x.to_le_bytes()).collect();
    xxh64(&bytes)
}

fn common(a: &Tree, b: &Tree) -> Option<u32> {
    a.comps.iter().copied().find(|&c| b.reaches(c))
}

struct Grower<'a> {
    ctx: &'a Context<'a>,
    rng: Rng,
    scratch: crate::collision::Scratch,
    budget: usize,
}

impl Grower<'_> {
    /// RRT-Connect between the two trees, linking every new node to the roadmap. A side that
    /// reaches no component grows alone while the other reaches one (growing from a joined
    /// endpoint finds nothing its links do not).
    fn grow(&mut self, s: &mut Tree, g: &mut Tree) -> Option<Joint> {
        let cx = self.ctx.complex;
        let dof = cx.dof;
        let step = self.step();
        let mut target = vec![0.0; dof];
        let mut added = 0;
        let only = match (s.comps.is_empty(), g.comps.is_empty()) {
            (true, false) => Some(true),
            (false, true) => Some(false),
            _ => None,
        };
        for round in 0..self.budget.saturating_mul(ATTEMPTS_PER_NODE) {
            if added >= self.budget || self.ctx.cancel.is_some_and(|c| c.is_set()) {
                return None;
            }
            let start_side = only.unwrap_or(round % 2 == 0);
            let (a, b) = if start_side { (&mut *s, &mut *g) } else { (&mut *g, &mut *s) };
            self.aim(b, &mut target);
            let Some(new) = self.extend(a, &target, step) else { continue };
            added += 1;
            if let Some(c) = self.link(a, new, b) {
                return Some(Joint::Through(c));
            }
            // Pull the other tree toward the new node.
            let goal_q = a.config(new, dof).to_vec();
            loop {
                let (near, d) = b.nearest(&goal_q, cx);
                if d <= step {
                    if self.motion_ok(b.config(near, dof), &goal_q) {
                        let (ks, kg) = if start_side { (new, near) } else { (near, new) };
                        return Some(Joint::Meet(ks, kg));
                    }
                    break;
                }
                if only.is_some() || added >= self.budget {
                    break;
                }
                let Some(k) = self.extend(b, &goal_q, step) else { break };
                added += 1;
                if let Some(c) = self.link(b, k, a) {
                    return Some(Joint::Through(c));
                }
            }
        }
        None
    }

    /// Where the next extension aims: mostly a random configuration; sometimes the other
    /// side's root, or a roadmap vertex of a component the other side reaches.
    fn aim(&mut self, other: &Tree, target: &mut [f64]) {
        let cx = self.ctx.complex;
        let dof = cx.dof;
        let x = self.rng.uniform();
        if x < ROOT_BIAS {
            target.copy_from_slice(other.config(0, dof));
            return;
        }
        if x < ROOT_BIAS + COMPONENT_BIAS && !other.comps.is_empty() && cx.num_vertices() > 0 {
            for _ in 0..32 {
                let v = self.rng.below(cx.num_vertices());
                if other.reaches(cx.component[v]) {
                    target.copy_from_slice(cx.vertex(v));
                    return;
                }
            }
        }
        cx.space.sample_uniform(&mut self.rng, target);
    }

    /// The step of an extension: the roadmap's connection radius (edges of that length are
    /// what the roadmap validates), else a tenth of the space's diagonal.
    fn step(&self) -> f64 {
        let cx = self.ctx.complex;
        if cx.radius.is_finite() && cx.radius > 0.0 {
            return cx.radius;
        }
        (cx.space.distance(&cx.space.lower, &cx.space.upper) / 10.0).max(1e-9)
    }

    fn motion_ok(&mut self, a: &[f64], b: &[f64]) -> bool {
        let c = self.ctx.checker;
        self.ctx.limits.motion_allowed(&c.space, a, b) && c.motion_valid(a, b, false, &mut self.scratch)
    }

    /// Add a node one step from the tree's nearest node toward `target`, if that motion is
    /// valid; its index.
    fn extend(&mut self, t: &mut Tree, target: &[f64], step: f64) -> Option<usize> {
        let cx = self.ctx.complex;
        let dof = cx.dof;
        let (near, d) = t.nearest(target, cx);
        if d <= 1e-12 {
            return None;
        }
        let mut q = vec![0.0; dof];
        // The radius suits the roadmap's open space; near a narrow endpoint (a hand inside a
        // shelf) only short motions are free, so a blocked step is retried shorter.
        let mut len = step.min(d);
        let from = t.config(near, dof).to_vec();
        loop {
            cx.space.interpolate(&from, target, len / d, &mut q);
            if self.ctx.checker.is_valid(&q, &mut self.scratch) && self.motion_ok(&from, &q) {
                break;
            }
            len *= 0.5;
            if len < step / SHORTEST_STEP {
                return None;
            }
        }
        t.configs.extend_from_slice(&q);
        t.parent.push(near as u32);
        t.link.push(None);
        Some(t.len(dof) - 1)
    }

    /// Link node k of `t` to a near roadmap vertex of a component `t` does not reach yet
    /// (those `other` reaches first); the component both sides now reach, if any.
    fn link(&mut self, t: &mut Tree, k: usize, other: &Tree) -> Option<u32> {
        let cx = self.ctx.complex;
        let q = t.config(k, cx.dof).to_vec();
        let mut cands: Vec<(u32, f64)> = cx.kdtree.nearest(&q, LINK_CANDIDATES).into_iter().filter(|&(v, _)| !t.reaches(cx.component[v as usize])).collect();
        cands.sort_by_key(|&(v, _)| !other.reaches(cx.component[v as usize]));
        let mut tried: Vec<u32> = Vec::new();
        for (v, _) in cands {
            let comp = cx.component[v as usize];
            if tried.len() >= LINK_TRIES {
                break;
            }
            if tried.contains(&comp) || t.reaches(comp) {
                continue;
            }
            tried.push(comp);
            let target = cx.vertex(v as usize);
            if self.motion_ok(&q, target) {
                t.link[k] = Some((v, cx.space.distance(&q, target)));
                let at = t.comps.binary_search(&comp).unwrap_err();
                t.comps.insert(at, comp);
                return other.reaches(comp).then_some(comp);
            }
        }
        None
    }
}

/// The local nodes and edges that make the connection: each side's branch from its root to
/// the node that meets the other side or links to the shared component.
fn branches(grower: &mut Grower, ov: &Overlay, s: &Tree, g: &Tree, joint: Joint) -> (Vec<f64>, Vec<(u32, u32, f64)>) {
    let cx = grower.ctx.complex;
    let mut out = Branches { grower, configs: Vec::new(), edges: Vec::new(), first: (ov.n + 2) as u32 };
    match joint {
        Joint::Meet(ks, kg) => {
            let a = out.chain(s, ks, ov.start_node());
            let b = out.chain(g, kg, ov.goal_node());
            let w = cx.space.distance(s.config(ks, cx.dof), g.config(kg, cx.dof));
            out.edges.push((a, b, w));
        }
        Joint::Through(comp) => {
            for (t, root) in [(s, ov.start_node()), (g, ov.goal_node())] {
                let own = |links: &[(u32, f64)]| links.iter().any(|&(v, _)| cx.component[v as usize] == comp);
                let links = if root == ov.start_node() { &ov.start_links } else { &ov.goal_links };
                if own(links) {
                    continue;
                }
                let k = (1..t.len(cx.dof))
                    .find(|&k| t.link[k].is_some_and(|(v, _)| cx.component[v as usize] == comp))
                    .expect("the side reaching the component has a node linked to it");
                let (v, w) = t.link[k].expect("linked");
                let id = out.chain(t, k, root);
                out.edges.push((id, v, w));
            }
        }
    }
    (out.configs, out.edges)
}

struct Branches<'a, 'g> {
    grower: &'a mut Grower<'g>,
    configs: Vec<f64>,
    edges: Vec<(u32, u32, f64)>,
    first: u32,
}

impl Branches<'_, '_> {
    /// Add the branch from the root of `t` (query node `root`) to its node k, shortened where
    /// a straight motion skips nodes (the trees step at most the radius, less near obstacles);
    /// k's query node.
    fn chain(&mut self, t: &Tree, k: usize, root: u32) -> u32 {
        let cx = self.grower.ctx.complex;
        let dof = cx.dof;
        let mut path = vec![k];
        while *path.last().expect("non-empty") != 0 {
            let p = t.parent[*path.last().expect("non-empty")] as usize;
            path.push(p);
        }
        path.reverse();
        let path = self.shortcut(t, &path);
        let mut prev = root;
        for w in path.windows(2) {
            let id = self.first + (self.configs.len() / dof) as u32;
            self.configs.extend_from_slice(t.config(w[1], dof));
            self.edges.push((prev, id, cx.space.distance(t.config(w[0], dof), t.config(w[1], dof))));
            prev = id;
        }
        prev
    }

    /// Greedy shortcuts: from each kept node, the farthest later node (of the
    /// `SHORTCUT_TRIES` farthest) a valid straight motion reaches; else the next one (a tree
    /// edge).
    fn shortcut(&mut self, t: &Tree, path: &[usize]) -> Vec<usize> {
        let dof = self.grower.ctx.complex.dof;
        let mut kept = vec![path[0]];
        let mut i = 0;
        while i + 1 < path.len() {
            let mut j = i + 1; // the tree edge, valid
            for far in (i + 2..path.len()).rev().take(SHORTCUT_TRIES) {
                if self.grower.motion_ok(t.config(path[i], dof), t.config(path[far], dof)) {
                    j = far;
                    break;
                }
            }
            kept.push(path[j]);
            i = j;
        }
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tests::room_checker;
    use crate::graph::search::{QueryGraph, SearchWs};
    use crate::roadmap::{BuildParams, Roadmap};
    use std::sync::Arc;

    /// Small roadmaps of the walled room (a wall at x = 0 with a door) whose two sides are
    /// often not joined: wherever straight links leave start and goal unconnected, local
    /// growth connects them, every local edge is a valid motion, the roadmap is unchanged and
    /// the growth is the same each time.
    #[test]
    fn growth_connects_queries_straight_links_cannot() {
        let (start, goal) = ([-6.0, -6.0, 0.0], [6.0, -6.0, 0.3]);
        let mut grown = 0;
        for seed in 1..=12 {
            let rm = Roadmap::build(Arc::new(room_checker()), &BuildParams { topology: false, ..BuildParams::new(25, seed) }).unwrap();
            let plain = {
                let sl = rm.links(&start);
                let gl = rm.links(&goal);
                Overlay::new(&rm.complex, start.to_vec(), goal.to_vec(), sl, gl, None)
            };
            let mut ws = SearchWs::default();
            if rm.shortest(&plain, &mut ws).is_ok() {
                continue;
            }
            grown += 1;
            let ov = rm.overlay(&start, &goal).unwrap();
            assert!(!ov.local().is_empty(), "seed {seed}: no local growth");
            let path = rm.shortest(&ov, &mut ws).unwrap_or_else(|why| panic!("seed {seed}: {}", why.message()));
            let g = QueryGraph::new(&rm.complex, &ov);
            let mut s = rm.checker.scratch();
            for w in path.nodes.windows(2) {
                assert!(rm.checker.motion_valid(g.config(w[0]), g.config(w[1]), true, &mut s), "seed {seed}: edge {w:?} invalid");
            }
            for &(a, b, len) in &ov.local().edges {
                assert_eq!(g.edge_between(a, b).map(|x| x.1), Some(len));
                assert!((rm.checker.space.distance(g.config(a), g.config(b)) - len).abs() < 1e-12);
            }
            assert_eq!(rm.complex.num_vertices(), 25, "the roadmap is not changed");
            let again = rm.overlay(&start, &goal).unwrap();
            assert_eq!(again.local().configs, ov.local().configs, "seed {seed}: growth is deterministic");
        }
        assert!(grown >= 3, "the test needs roadmaps that do not join the query ({grown})");
    }

    /// Local nodes are ordinary nodes of the query graph: their edges are listed from both
    /// ends, with ids after the direct edge, and edge_ends inverts them.
    #[test]
    fn local_nodes_are_nodes_of_the_query_graph() {
        let rm = Roadmap::build(Arc::new(room_checker()), &BuildParams { topology: false, ..BuildParams::new(40, 3) }).unwrap();
        let (n, dof) = (rm.complex.num_vertices() as u32, rm.complex.dof);
        let ov = Overlay::new(&rm.complex, vec![-6.0, -5.0, 0.0], vec![6.0, 5.0, 0.0], vec![], vec![], None);
        let ov = ov.with_local(vec![-5.0, -4.0, 0.0, -4.0, -3.0, 0.0], vec![(n, n + 2, 1.0), (n + 2, n + 3, 1.5), (n + 3, 0, 2.0)], dof);
        assert_eq!(ov.num_nodes(), n as usize + 4);
        let g = QueryGraph::new(&rm.complex, &ov);
        assert_eq!(g.config(n + 3), &[-4.0, -3.0, 0.0]);
        let mut seen = Vec::new();
        g.for_each_neighbour(n + 2, |u, w, e| seen.push((u, w, e)));
        seen.sort_by_key(|x| x.0);
        let base = ov.direct_edge() + 1;
        assert_eq!(seen, vec![(n, 1.0, base), (n + 3, 1.5, base + 1)]);
        let mut from_vertex = Vec::new();
        g.for_each_neighbour(0, |u, _, e| from_vertex.push((u, e)));
        assert!(from_vertex.contains(&(n + 3, base + 2)));
        assert_eq!(g.edge_between(0, n + 3), Some((base + 2, 2.0)));
        assert_eq!(g.edge_between(n + 3, 0), Some((base + 2, 2.0)));
        assert_eq!(g.edge_ends(base + 1), (n + 2, n + 3));
        assert_eq!(ov.num_edge_ids(), base as usize + 3);
        // A new start keeps the local nodes and the edges that do not touch the old start.
        let moved = Overlay::new(&rm.complex, vec![-5.5, -4.5, 0.0], vec![6.0, 5.0, 0.0], vec![], vec![], None).with_local_of(&ov, dof, vec![(n, n + 2, 0.7)]);
        assert_eq!(moved.local().edges, vec![(n + 2, n + 3, 1.5), (n + 3, 0, 2.0), (n, n + 2, 0.7)]);
    }
}

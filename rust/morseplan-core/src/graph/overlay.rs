//! A query's graph: the roadmap's complex with the start and the goal joined to it by validated
//! edges (two extra nodes) and the nodes of a local tree where straight edges could not join
//! them, so that a query never copies or changes the roadmap.

use super::search::NONE;
use crate::graph::complex::Complex;
use std::collections::HashMap;

/// A query's start and goal, joined to the roadmap. Node ids: roadmap vertices 0..n, then
/// START = n, GOAL = n + 1 and the local nodes n + 2.. (`Local`: configurations a local tree
/// added where straight links could not join an endpoint). Edge ids: roadmap edges 0..m, then
/// the start links, the goal links, the direct start-goal edge and the local edges.
#[derive(Clone, Debug)]
pub struct Overlay {
    pub n: usize,
    pub m: usize,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    pub start_links: Vec<(u32, f64)>,
    pub goal_links: Vec<(u32, f64)>,
    pub direct: Option<f64>,
    /// Dense lookups vertex -> index into start_links / goal_links (NONE if not linked).
    start_of: Vec<u32>,
    goal_of: Vec<u32>,
    local: Local,
}

/// Nodes and edges added to one query's graph by local growth (`crate::grow`): flat
/// configurations of the nodes n + 2.., and edges between any two query-graph nodes, each a
/// validated straight motion. Empty for almost every query.
#[derive(Clone, Debug, Default)]
pub struct Local {
    pub configs: Vec<f64>,
    pub edges: Vec<(u32, u32, f64)>,
    /// Per node: (neighbour, length, edge id) over the local edges; filled by `Overlay::with_local`.
    adj: HashMap<u32, Vec<(u32, f64, u32)>>,
}

impl Local {
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty() && self.configs.is_empty()
    }
    /// Number of local nodes.
    pub fn len(&self, dof: usize) -> usize {
        self.configs.len().checked_div(dof).unwrap_or(0)
    }
}

/// The roadmap vertex id of each node of a query graph over `n` roadmap vertices, -1 for the
/// nodes beyond them (see `Overlay::roadmap_ids`).
pub fn roadmap_ids(n: usize, nodes: &[u32]) -> Vec<i64> {
    nodes.iter().map(|&v| if (v as usize) < n { i64::from(v) } else { -1 }).collect()
}

impl Overlay {
    /// The roadmap vertex id of each query-graph node, -1 for the nodes the query added (its
    /// start and goal, a local tree's nodes) and for points off the graph (a shortcut's).
    pub fn roadmap_ids(&self, nodes: &[u32]) -> Vec<i64> {
        roadmap_ids(self.n, nodes)
    }

    pub fn new(cx: &Complex, start: Vec<f64>, goal: Vec<f64>, start_links: Vec<(u32, f64)>, goal_links: Vec<(u32, f64)>, direct: Option<f64>) -> Self {
        let n = cx.num_vertices();
        let mut start_of = vec![NONE; n];
        for (k, &(v, _)) in start_links.iter().enumerate() {
            start_of[v as usize] = k as u32;
        }
        let mut goal_of = vec![NONE; n];
        for (k, &(v, _)) in goal_links.iter().enumerate() {
            goal_of[v as usize] = k as u32;
        }
        Overlay { n: cx.num_vertices(), m: cx.num_edges(), start, goal, start_links, goal_links, direct, start_of, goal_of, local: Local::default() }
    }
    /// The overlay with local nodes (flat configurations, ids n + 2..) and local edges
    /// (query-graph node ids at both ends, lengths) added. Edges naming a node that does not
    /// exist are a bug of the caller: they panic here, before any search.
    pub fn with_local(mut self, configs: Vec<f64>, edges: Vec<(u32, u32, f64)>, dof: usize) -> Self {
        let nodes = (self.n + 2 + configs.len().checked_div(dof).unwrap_or(0)) as u32;
        let base = self.direct_edge() + 1;
        let mut adj: HashMap<u32, Vec<(u32, f64, u32)>> = HashMap::new();
        for (k, &(a, b, w)) in edges.iter().enumerate() {
            assert!(a < nodes && b < nodes && a != b, "local edge ({a}, {b}) outside the {nodes} query nodes");
            adj.entry(a).or_default().push((b, w, base + k as u32));
            adj.entry(b).or_default().push((a, w, base + k as u32));
        }
        self.local = Local { configs, edges, adj };
        self
    }
    /// The local nodes and edges of `other` (an overlay of the same query whose start was
    /// another configuration): the ones that do not touch its start, which is not a node here
    /// (the new start has the same node id), plus `extra` edges.
    pub fn with_local_of(self, other: &Overlay, dof: usize, extra: Vec<(u32, u32, f64)>) -> Self {
        if other.local.is_empty() && extra.is_empty() {
            return self;
        }
        let s = other.start_node();
        let mut edges: Vec<(u32, u32, f64)> = other.local.edges.iter().copied().filter(|&(a, b, _)| a != s && b != s).collect();
        edges.extend(extra);
        self.with_local(other.local.configs.clone(), edges, dof)
    }
    pub fn local(&self) -> &Local {
        &self.local
    }
    pub fn start_node(&self) -> u32 {
        self.n as u32
    }
    pub fn goal_node(&self) -> u32 {
        self.n as u32 + 1
    }
    pub fn num_nodes(&self) -> usize {
        self.n + 2 + self.local.configs.len().checked_div(self.start.len()).unwrap_or(0)
    }
    pub fn num_edge_ids(&self) -> usize {
        self.m + self.start_links.len() + self.goal_links.len() + 1 + self.local.edges.len()
    }
    pub fn direct_edge(&self) -> u32 {
        (self.m + self.start_links.len() + self.goal_links.len()) as u32
    }
    /// Is `v` a roadmap vertex (not the start, the goal or a local node)?
    #[inline]
    pub fn is_vertex(&self, v: u32) -> bool {
        (v as usize) < self.n
    }
}

/// The roadmap seen by one query.
#[derive(Clone, Copy)]
pub struct QueryGraph<'a> {
    pub cx: &'a Complex,
    pub ov: &'a Overlay,
}

impl<'a> QueryGraph<'a> {
    pub fn new(cx: &'a Complex, ov: &'a Overlay) -> Self {
        QueryGraph { cx, ov }
    }

    pub fn config(&self, v: u32) -> &'a [f64] {
        let v = v as usize;
        let ov = self.ov;
        if v < ov.n {
            self.cx.vertex(v)
        } else if v == ov.n {
            &ov.start
        } else if v == ov.n + 1 {
            &ov.goal
        } else {
            let d = ov.start.len();
            &ov.local.configs[(v - ov.n - 2) * d..(v - ov.n - 1) * d]
        }
    }

    /// Visit (neighbour, edge length, edge id) of node v.
    #[inline]
    pub fn for_each_neighbour(&self, v: u32, mut f: impl FnMut(u32, f64, u32)) {
        let ov = self.ov;
        let (s, g) = (ov.start_node(), ov.goal_node());
        let base_s = ov.m as u32;
        let base_g = (ov.m + ov.start_links.len()) as u32;
        if v == s {
            for (k, &(u, w)) in ov.start_links.iter().enumerate() {
                f(u, w, base_s + k as u32);
            }
            if let Some(w) = ov.direct {
                f(g, w, ov.direct_edge());
            }
        } else if v == g {
            for (k, &(u, w)) in ov.goal_links.iter().enumerate() {
                f(u, w, base_g + k as u32);
            }
            if let Some(w) = ov.direct {
                f(s, w, ov.direct_edge());
            }
        } else if (v as usize) < ov.n {
            let vi = v as usize;
            let (lo, hi) = (self.cx.offsets[vi] as usize, self.cx.offsets[vi + 1] as usize);
            let (t, e, w) = (&self.cx.targets[lo..hi], &self.cx.adj_edge[lo..hi], &self.cx.adj_len[lo..hi]);
            for k in 0..t.len() {
                f(t[k], w[k], e[k]);
            }
            let k = ov.start_of[vi];
            if k != NONE {
                f(s, ov.start_links[k as usize].1, base_s + k);
            }
            let k = ov.goal_of[vi];
            if k != NONE {
                f(g, ov.goal_links[k as usize].1, base_g + k);
            }
        }
        if !ov.local.adj.is_empty() {
            if let Some(list) = ov.local.adj.get(&v) {
                for &(u, w, e) in list {
                    f(u, w, e);
                }
            }
        }
    }

    /// The edge joining u and v, if any: (edge id, length).
    pub fn edge_between(&self, u: u32, v: u32) -> Option<(u32, f64)> {
        let ov = self.ov;
        if !ov.local.adj.is_empty() {
            if let Some(&(_, w, e)) = ov.local.adj.get(&u).and_then(|list| list.iter().find(|x| x.0 == v)) {
                return Some((e, w));
            }
            if u as usize >= ov.n + 2 || v as usize >= ov.n + 2 {
                return None;
            }
        }
        let (s, g) = (ov.start_node(), ov.goal_node());
        let (a, b) = if u == s || u == g { (u, v) } else { (v, u) };
        if a == s || a == g {
            if b == s || b == g {
                return if a != b { ov.direct.map(|w| (ov.direct_edge(), w)) } else { None };
            }
            let (index, links, base) = if a == s { (&ov.start_of, &ov.start_links, ov.m) } else { (&ov.goal_of, &ov.goal_links, ov.m + ov.start_links.len()) };
            let k = index[b as usize];
            return (k != NONE).then(|| ((base + k as usize) as u32, links[k as usize].1));
        }
        let nb = self.cx.neighbours(a as usize);
        let k = nb.binary_search(&b).ok()?;
        let off = self.cx.offsets[a as usize] as usize + k;
        Some((self.cx.adj_edge[off], self.cx.adj_len[off]))
    }

    /// The endpoints of an edge id.
    pub fn edge_ends(&self, e: u32) -> (u32, u32) {
        let ov = self.ov;
        let e = e as usize;
        if e < ov.m {
            self.cx.edges[e]
        } else if e < ov.m + ov.start_links.len() {
            (ov.start_node(), ov.start_links[e - ov.m].0)
        } else if e < ov.m + ov.start_links.len() + ov.goal_links.len() {
            (ov.goal_links[e - ov.m - ov.start_links.len()].0, ov.goal_node())
        } else if e == ov.direct_edge() as usize {
            (ov.start_node(), ov.goal_node())
        } else {
            let (a, b, _) = ov.local.edges[e - ov.direct_edge() as usize - 1];
            (a, b)
        }
    }
}

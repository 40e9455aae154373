//! The stream graph of a flowsheet: strongly connected components (Tarjan), their simple
//! cycles, the tear streams of each, and the calculation order.
//!
//! Nodes are blocks and calculators. An edge carries the stream that makes it (a block's
//! outlet into the block or calculator that uses it) or none (a block result read by a
//! calculator, a calculator setting a parameter or a feed). Tearing a stream cuts every edge it
//! carries. The tear set of a component is chosen to use as few streams as possible that are
//! not preferred (named in the solver settings or given an estimate, as Aspen Plus prefers
//! streams with estimates), then, as IDAES and FOQUS choose it, to tear each cycle as few
//! times as possible and to use as few streams as possible; among equals the first in stream
//! order. Streams that lie
//! on the same cycles are interchangeable, so the search runs over one stream of each kind;
//! it is exact (an enumeration of subsets by size) up to [`EXACT_LIMIT`] kinds, greedy beyond.

use std::collections::{BTreeMap, BTreeSet};

/// Kinds of candidate streams (streams on the same cycles are one kind) in one component up to
/// which the tear set is found by enumeration.
pub const EXACT_LIMIT: usize = 20;
/// Simple cycles of one component beyond which the search stops listing them.
pub const CYCLE_LIMIT: usize = 20_000;

#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Edge {
    pub from: usize,
    pub to: usize,
    pub stream: Option<usize>,
}

#[derive(Clone, Debug, Default)]
pub struct Graph {
    pub nodes: usize,
    pub edges: Vec<Edge>,
}

/// One strongly connected component in calculation order, with its tears.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    /// Nodes in the order they are computed once the tears are set.
    pub order: Vec<usize>,
    /// Torn streams (empty for a single node without a loop).
    pub tears: Vec<usize>,
    /// Cycles of the component, as sets of the streams along them.
    pub cycles: usize,
    /// Whether the tear set was found by exact enumeration.
    pub exact: bool,
}

/// Why the graph cannot be ordered.
#[derive(Clone, Debug, PartialEq)]
pub enum GraphError {
    /// A cycle carries no stream (a calculator that sets what it reads through a block).
    NoStreamInCycle { nodes: Vec<usize> },
}

impl Graph {
    fn successors(&self) -> Vec<Vec<usize>> {
        let mut s = vec![Vec::new(); self.nodes];
        for e in &self.edges {
            if !s[e.from].contains(&e.to) {
                s[e.from].push(e.to);
            }
        }
        for v in &mut s {
            v.sort_unstable();
        }
        s
    }

    /// Strongly connected components in topological order (sources first), each sorted.
    pub fn sccs(&self) -> Vec<Vec<usize>> {
        let succ = self.successors();
        let n = self.nodes;
        let mut index = vec![usize::MAX; n];
        let mut low = vec![0; n];
        let mut on_stack = vec![false; n];
        let mut stack = Vec::new();
        let mut out = Vec::new();
        let mut counter = 0;
        // Iterative Tarjan: (node, next successor position).
        for root in 0..n {
            if index[root] != usize::MAX {
                continue;
            }
            let mut work = vec![(root, 0usize)];
            index[root] = counter;
            low[root] = counter;
            counter += 1;
            stack.push(root);
            on_stack[root] = true;
            while let Some(&mut (v, ref mut pos)) = work.last_mut() {
                if *pos < succ[v].len() {
                    let w = succ[v][*pos];
                    *pos += 1;
                    if index[w] == usize::MAX {
                        index[w] = counter;
                        low[w] = counter;
                        counter += 1;
                        stack.push(w);
                        on_stack[w] = true;
                        work.push((w, 0));
                    } else if on_stack[w] {
                        low[v] = low[v].min(index[w]);
                    }
                } else {
                    work.pop();
                    if let Some(&(u, _)) = work.last() {
                        low[u] = low[u].min(low[v]);
                    }
                    if low[v] == index[v] {
                        let mut comp = Vec::new();
                        loop {
                            let w = stack.pop().expect("Tarjan stack holds the component");
                            on_stack[w] = false;
                            comp.push(w);
                            if w == v {
                                break;
                            }
                        }
                        comp.sort_unstable();
                        out.push(comp);
                    }
                }
            }
        }
        // Tarjan emits components in reverse topological order.
        out.reverse();
        out
    }

    /// The simple cycles inside `comp`, each as the set of streams along it (one set per
    /// choice among parallel streams), or `None` past [`CYCLE_LIMIT`]. A cycle along an edge
    /// without a stream contributes a set without that edge.
    pub fn cycles(&self, comp: &[usize]) -> Result<Option<Vec<BTreeSet<usize>>>, GraphError> {
        let inside: BTreeSet<usize> = comp.iter().copied().collect();
        let edges: Vec<&Edge> = self
            .edges
            .iter()
            .filter(|e| inside.contains(&e.from) && inside.contains(&e.to))
            .collect();
        let mut out: Vec<BTreeSet<usize>> = Vec::new();
        // Depth-first from each start node over nodes above it, so that each cycle is found
        // once, at its smallest node.
        for &start in comp {
            let mut path_nodes = vec![start];
            let mut path_edges: Vec<usize> = Vec::new();
            let mut next = vec![0usize];
            while let Some(&v) = path_nodes.last() {
                let k = next.last_mut().expect("one position per node");
                let mut advanced = false;
                while *k < edges.len() {
                    let ei = *k;
                    *k += 1;
                    let e = edges[ei];
                    if e.from != v || e.to < start {
                        continue;
                    }
                    if e.to == start {
                        let mut set = BTreeSet::new();
                        let mut any = false;
                        for &pe in path_edges.iter().chain(std::iter::once(&ei)) {
                            if let Some(s) = edges[pe].stream {
                                set.insert(s);
                                any = true;
                            }
                        }
                        if !any {
                            let mut nodes = path_nodes.clone();
                            nodes.sort_unstable();
                            return Err(GraphError::NoStreamInCycle { nodes });
                        }
                        out.push(set);
                        if out.len() > CYCLE_LIMIT {
                            return Ok(None);
                        }
                        continue;
                    }
                    if path_nodes.contains(&e.to) {
                        continue;
                    }
                    path_nodes.push(e.to);
                    path_edges.push(ei);
                    next.push(0);
                    advanced = true;
                    break;
                }
                if !advanced {
                    path_nodes.pop();
                    path_edges.pop();
                    next.pop();
                }
            }
        }
        out.sort();
        out.dedup();
        Ok(Some(out))
    }

    /// Nodes of `comp` in an order that respects every edge not torn (smallest first among
    /// the ready ones), or `None` if the tears leave a cycle.
    pub fn order(&self, comp: &[usize], tears: &[usize]) -> Option<Vec<usize>> {
        let inside: BTreeSet<usize> = comp.iter().copied().collect();
        let mut indeg: std::collections::BTreeMap<usize, usize> =
            comp.iter().map(|&v| (v, 0)).collect();
        let live: Vec<&Edge> = self
            .edges
            .iter()
            .filter(|e| {
                inside.contains(&e.from)
                    && inside.contains(&e.to)
                    && !e.stream.is_some_and(|s| tears.contains(&s))
            })
            .collect();
        for e in &live {
            *indeg.get_mut(&e.to).expect("node of the component") += 1;
        }
        let mut ready: BTreeSet<usize> = indeg
            .iter()
            .filter(|(_, &d)| d == 0)
            .map(|(&v, _)| v)
            .collect();
        let mut order = Vec::new();
        while let Some(v) = ready.pop_first() {
            order.push(v);
            for e in live.iter().filter(|e| e.from == v) {
                let d = indeg.get_mut(&e.to).expect("node of the component");
                *d -= 1;
                if *d == 0 {
                    ready.insert(e.to);
                }
            }
        }
        (order.len() == comp.len()).then_some(order)
    }

    /// Components in calculation order, each with its tears and internal order.
    pub fn plan(&self, preferred: &[usize]) -> Result<Vec<Component>, GraphError> {
        let mut out = Vec::new();
        for comp in self.sccs() {
            let self_loop = self
                .edges
                .iter()
                .any(|e| e.from == comp[0] && e.to == comp[0]);
            if comp.len() == 1 && !self_loop {
                out.push(Component {
                    order: comp,
                    tears: vec![],
                    cycles: 0,
                    exact: true,
                });
                continue;
            }
            let cycles = self.cycles(&comp)?;
            let (tears, exact, n) = match &cycles {
                Some(c) => {
                    let (t, exact) = choose_tears(c, preferred);
                    (t, exact, c.len())
                }
                None => (greedy_by_graph(self, &comp, preferred), false, CYCLE_LIMIT),
            };
            let order = self
                .order(&comp, &tears)
                .ok_or_else(|| GraphError::NoStreamInCycle {
                    nodes: comp.clone(),
                })?;
            out.push(Component {
                order,
                tears,
                cycles: n,
                exact,
            });
        }
        Ok(out)
    }
}

/// The score of a tear set: (number of streams that are not preferred, largest number of
/// tears on one cycle, number of tears); smaller is better.
fn score(
    set: &[usize],
    cycles: &[BTreeSet<usize>],
    preferred: &[usize],
) -> Option<(usize, usize, usize)> {
    let mut worst = 0;
    for c in cycles {
        let hits = set.iter().filter(|s| c.contains(s)).count();
        if hits == 0 {
            return None;
        }
        worst = worst.max(hits);
    }
    let pref = set.iter().filter(|s| preferred.contains(s)).count();
    Some((set.len() - pref, worst, set.len()))
}

/// The best tear set over `cycles` (see the module's rule), and whether it is exact.
pub fn choose_tears(cycles: &[BTreeSet<usize>], preferred: &[usize]) -> (Vec<usize>, bool) {
    let cand: Vec<usize> = cycles
        .iter()
        .flatten()
        .copied()
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    if cycles.is_empty() {
        return (vec![], true);
    }
    // Streams on the same cycles are interchangeable: keep one of each kind (a preferred one
    // if there is one, else the first), which makes the search exact for any number of
    // streams when the cycles are few.
    let mut kinds: BTreeMap<Vec<usize>, usize> = BTreeMap::new();
    for &s in &cand {
        let sig: Vec<usize> = (0..cycles.len())
            .filter(|&k| cycles[k].contains(&s))
            .collect();
        let e = kinds.entry(sig).or_insert(s);
        if preferred.contains(&s) && !preferred.contains(e) {
            *e = s;
        }
    }
    let mut cand: Vec<usize> = kinds.into_values().collect();
    cand.sort_unstable();
    if cand.len() > EXACT_LIMIT {
        return (greedy(cycles, preferred), false);
    }
    let m = cand.len();
    // Bit masks of the cycles over the candidates.
    let masks: Vec<u64> = cycles
        .iter()
        .map(|c| {
            (0..m)
                .filter(|&i| c.contains(&cand[i]))
                .map(|i| 1u64 << i)
                .fold(0, |a, b| a | b)
        })
        .collect();
    let pref_mask: u64 = cand
        .iter()
        .enumerate()
        .filter(|(_, s)| preferred.contains(s))
        .map(|(i, _)| 1u64 << i)
        .fold(0, |a, b| a | b);
    let mut best: Option<((usize, usize, usize), u64)> = None;
    for k in 1..=m {
        if best.is_some_and(|((n, w, _), _)| n == 0 && w == 1) {
            break;
        }
        // Subsets of size k in increasing order (Gosper's hack).
        let mut set: u64 = (1u64 << k) - 1;
        let limit: u64 = 1u64 << m;
        while set < limit {
            let mut worst = 0;
            let mut covers = true;
            for &c in &masks {
                let hits = (c & set).count_ones() as usize;
                if hits == 0 {
                    covers = false;
                    break;
                }
                worst = worst.max(hits);
            }
            if covers {
                let sc = (k - (set & pref_mask).count_ones() as usize, worst, k);
                if best.is_none_or(|(b, _)| sc < b) {
                    best = Some((sc, set));
                }
            }
            let c = set & set.wrapping_neg();
            let r = set + c;
            set = (((r ^ set) >> 2) / c) | r;
        }
    }
    let (_, set) = best.expect("tearing every candidate covers every cycle");
    let tears = (0..m)
        .filter(|i| set >> i & 1 == 1)
        .map(|i| cand[i])
        .collect();
    (tears, true)
}

/// Greedy cover: repeatedly tear the stream on the most untorn cycles (preferred first on a
/// tie, then the smallest index).
fn greedy(cycles: &[BTreeSet<usize>], preferred: &[usize]) -> Vec<usize> {
    let mut open: Vec<&BTreeSet<usize>> = cycles.iter().collect();
    let mut tears = Vec::new();
    while !open.is_empty() {
        let mut count: std::collections::BTreeMap<usize, usize> = Default::default();
        for c in &open {
            for &s in c.iter() {
                *count.entry(s).or_default() += 1;
            }
        }
        let (&s, _) = count
            .iter()
            .max_by_key(|(s, n)| (**n, preferred.contains(s), std::cmp::Reverse(**s)))
            .expect("an open cycle has a stream");
        tears.push(s);
        open.retain(|c| !c.contains(&s));
    }
    tears.sort_unstable();
    tears
}

/// Greedy tearing when the cycles are too many to list: tear streams until the component
/// orders, each time the stream whose edge closes a back edge of a depth-first search.
fn greedy_by_graph(g: &Graph, comp: &[usize], preferred: &[usize]) -> Vec<usize> {
    let mut tears: Vec<usize> = Vec::new();
    let mut streams: Vec<usize> = g
        .edges
        .iter()
        .filter(|e| comp.contains(&e.from) && comp.contains(&e.to))
        .filter_map(|e| e.stream)
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    streams.sort_by_key(|s| (!preferred.contains(s), *s));
    for s in streams {
        if g.order(comp, &tears).is_some() {
            break;
        }
        tears.push(s);
    }
    // Drop tears that are not needed, last first.
    let mut k = tears.len();
    while k > 0 {
        k -= 1;
        let mut fewer = tears.clone();
        fewer.remove(k);
        if g.order(comp, &fewer).is_some() {
            tears = fewer;
        }
    }
    tears.sort_unstable();
    tears
}

/// Whether `tears` breaks every cycle: used by tests that enumerate all tear sets.
pub fn is_tear_set(cycles: &[BTreeSet<usize>], tears: &[usize]) -> bool {
    score(tears, cycles, &[]).is_some()
}

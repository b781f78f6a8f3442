//! A compact, undirected graph with integer edge costs: the one map type every MAPF solver uses.

use std::collections::VecDeque;

/// Cost in integer units. Unit-cost graphs count timesteps; metric graphs count millimetres
/// (see [`Graph::METRIC_SCALE`]). Integers keep priority queues exact and deterministic.
pub type Cost = u64;

/// Distance value for vertices that cannot reach the goal.
pub const UNREACHABLE: Cost = Cost::MAX;

/// Vertices `0..n` with adjacency lists in compressed (CSR) form.
///
/// Time is discrete in every solver: one step moves an agent along one edge or keeps it in place.
/// What a step *costs* is a property of the graph:
/// - unit graphs (MovingAI grids): every move and every wait costs 1, so cost = arrival time;
/// - metric graphs (ORION lattice): a move costs the edge length and a wait costs
///   [`Graph::wait_cost`] (by default the shortest edge), both in millimetres.
///
/// Edges are undirected: constructors insert both directions.
#[derive(Clone, Debug)]
pub struct Graph {
    offsets: Vec<u32>,
    targets: Vec<u32>,
    costs: Vec<Cost>,
    wait_cost: Cost,
    unit: bool,
    /// Optional (row, col) per vertex, for grid graphs (used by `--paths` output).
    cells: Option<Vec<(u32, u32)>>,
    /// Optional metric position per vertex (metres), for lattice graphs.
    positions: Option<Vec<[f64; 2]>>,
}

impl Graph {
    /// Millimetres per metre: the integer scale of metric costs.
    pub const METRIC_SCALE: f64 = 1000.0;

    fn from_lists(adj: Vec<Vec<(u32, Cost)>>, wait_cost: Cost, unit: bool) -> Self {
        let mut offsets = Vec::with_capacity(adj.len() + 1);
        let mut targets = Vec::new();
        let mut costs = Vec::new();
        offsets.push(0u32);
        for mut list in adj {
            // Sorted adjacency makes neighbour order (and thus tie-breaking) independent of input order.
            list.sort_unstable();
            list.dedup_by_key(|e| e.0);
            for (v, c) in list {
                targets.push(v);
                costs.push(c);
            }
            offsets.push(targets.len() as u32);
        }
        Graph { offsets, targets, costs, wait_cost, unit, cells: None, positions: None }
    }

    /// A 4-connected unit-cost grid. `passable(row, col)` says which cells are vertices; vertices
    /// are numbered row-major over passable cells only.
    pub fn grid4(height: usize, width: usize, passable: impl Fn(usize, usize) -> bool) -> Self {
        let mut id = vec![u32::MAX; height * width];
        let mut cells = Vec::new();
        for r in 0..height {
            for c in 0..width {
                if passable(r, c) {
                    id[r * width + c] = cells.len() as u32;
                    cells.push((r as u32, c as u32));
                }
            }
        }
        let mut adj = vec![Vec::new(); cells.len()];
        for (v, &(r, c)) in cells.iter().enumerate() {
            let (r, c) = (r as i64, c as i64);
            for (dr, dc) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (nr, nc) = (r + dr, c + dc);
                if nr < 0 || nc < 0 || nr >= height as i64 || nc >= width as i64 {
                    continue;
                }
                let u = id[nr as usize * width + nc as usize];
                if u != u32::MAX {
                    adj[v].push((u, 1));
                }
            }
        }
        let mut g = Self::from_lists(adj, 1, true);
        g.cells = Some(cells);
        g
    }

    /// A unit-cost graph from an undirected edge list (every move and wait costs 1).
    pub fn unit(n: usize, edges: &[(usize, usize)]) -> Self {
        let mut adj = vec![Vec::new(); n];
        for &(u, v) in edges {
            assert!(u < n && v < n, "edge ({u}, {v}) out of range 0..{n}");
            if u != v {
                adj[u].push((v as u32, 1));
                adj[v].push((u as u32, 1));
            }
        }
        Self::from_lists(adj, 1, true)
    }

    /// A metric graph (e.g. the ORION 4 m lattice with its 5×5 neighbourhood): nodes at
    /// `positions` (metres), undirected `edges` given by the caller, each costing its Euclidean
    /// length. Waiting one step costs `wait_cost_m` metres, or the shortest edge when `None`, so
    /// that standing still is never free but never dearer than the cheapest move.
    pub fn metric(positions: Vec<[f64; 2]>, edges: &[(usize, usize)], wait_cost_m: Option<f64>) -> Self {
        let n = positions.len();
        let mut adj = vec![Vec::new(); n];
        let mut min_cost = Cost::MAX;
        for &(u, v) in edges {
            assert!(u < n && v < n, "edge ({u}, {v}) out of range 0..{n}");
            if u == v {
                continue;
            }
            let (a, b) = (positions[u], positions[v]);
            let len = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            let c = ((len * Self::METRIC_SCALE).round() as Cost).max(1);
            min_cost = min_cost.min(c);
            adj[u].push((v as u32, c));
            adj[v].push((u as u32, c));
        }
        let wait = match wait_cost_m {
            Some(w) => ((w * Self::METRIC_SCALE).round() as Cost).max(1),
            None if min_cost == Cost::MAX => 1,
            None => min_cost,
        };
        let mut g = Self::from_lists(adj, wait, false);
        g.positions = Some(positions);
        g
    }

    /// Number of vertices.
    #[inline]
    pub fn num_vertices(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Number of directed edges (twice the undirected count).
    pub fn num_directed_edges(&self) -> usize {
        self.targets.len()
    }

    /// Neighbours of `v` with the cost of moving there.
    #[inline]
    pub fn neighbors(&self, v: usize) -> impl Iterator<Item = (usize, Cost)> + '_ {
        let (a, b) = (self.offsets[v] as usize, self.offsets[v + 1] as usize);
        self.targets[a..b].iter().zip(&self.costs[a..b]).map(|(&t, &c)| (t as usize, c))
    }

    /// The cost of the move `u → v`, `None` when they are not adjacent (waits are not edges).
    pub fn edge_cost(&self, u: usize, v: usize) -> Option<Cost> {
        self.neighbors(u).find(|&(t, _)| t == v).map(|(_, c)| c)
    }

    /// Cost of one wait step.
    #[inline]
    pub fn wait_cost(&self) -> Cost {
        self.wait_cost
    }

    /// Whether every move and wait costs 1 (then cost equals time).
    #[inline]
    pub fn is_unit(&self) -> bool {
        self.unit
    }

    /// (row, col) of a grid vertex.
    pub fn cell(&self, v: usize) -> Option<(usize, usize)> {
        self.cells.as_ref().map(|c| (c[v].0 as usize, c[v].1 as usize))
    }

    /// Position (metres) of a metric vertex.
    pub fn position(&self, v: usize) -> Option<[f64; 2]> {
        self.positions.as_ref().map(|p| p[v])
    }

    /// The vertex at grid cell (row, col), if it is passable.
    pub fn vertex_at_cell(&self, row: usize, col: usize) -> Option<usize> {
        let cells = self.cells.as_ref()?;
        cells.binary_search(&(row as u32, col as u32)).ok()
    }

    /// Cost of going from every vertex to `goal` (Dijkstra; plain BFS on unit graphs).
    /// Used as the perfect single-agent heuristic and for the sum-of-costs lower bound.
    pub fn distances_to(&self, goal: usize) -> Vec<Cost> {
        let n = self.num_vertices();
        let mut dist = vec![UNREACHABLE; n];
        dist[goal] = 0;
        if self.unit {
            let mut queue = VecDeque::from([goal]);
            while let Some(u) = queue.pop_front() {
                for (v, _) in self.neighbors(u) {
                    if dist[v] == UNREACHABLE {
                        dist[v] = dist[u] + 1;
                        queue.push_back(v);
                    }
                }
            }
        } else {
            use std::cmp::Reverse;
            let mut heap = std::collections::BinaryHeap::from([Reverse((0, goal))]);
            while let Some(Reverse((d, u))) = heap.pop() {
                if d > dist[u] {
                    continue;
                }
                for (v, c) in self.neighbors(u) {
                    if d + c < dist[v] {
                        dist[v] = d + c;
                        heap.push(Reverse((d + c, v)));
                    }
                }
            }
        }
        dist
    }
}

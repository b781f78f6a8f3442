//! MovingAI benchmark files: `.map` grids and `.scen` scenarios (Stern et al., SoCS 2019).

use std::path::{Path, PathBuf};

use super::Graph;
use crate::error::{InputError, InputResult};

/// A MovingAI grid map. `.`, `G` and `S` are free; every other terrain letter (`@`, `O`, `T`, `W`)
/// is an obstacle, as in the MAPF benchmark suite.
#[derive(Clone, Debug)]
pub struct MovingAiMap {
    pub path: PathBuf,
    pub height: usize,
    pub width: usize,
    /// Row-major, `true` = free.
    pub free: Vec<bool>,
}

impl MovingAiMap {
    /// Reads and parses a `.map` file.
    pub fn load(path: impl AsRef<Path>) -> InputResult<Self> {
        let path = path.as_ref();
        let text =
            std::fs::read_to_string(path).map_err(|e| InputError::new(path, format!("cannot read map file: {e}")))?;
        Self::parse(path, &text)
    }

    /// Parses `.map` text; `path` only names the file in errors.
    pub fn parse(path: &Path, text: &str) -> InputResult<Self> {
        let err = |line: usize, msg: String| InputError::new(path, format!("line {line}: {msg}"));
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        let (mut height, mut width) = (None, None);
        loop {
            let Some((ln, line)) = lines.next() else {
                return Err(InputError::new(path, "missing `map` line before the grid"));
            };
            let mut parts = line.split_whitespace();
            match (parts.next(), parts.next()) {
                (Some("type"), _) => {}
                (Some("height"), Some(v)) => {
                    height = Some(v.parse::<usize>().map_err(|_| err(ln, format!("height `{v}` is not a number")))?)
                }
                (Some("width"), Some(v)) => {
                    width = Some(v.parse::<usize>().map_err(|_| err(ln, format!("width `{v}` is not a number")))?)
                }
                (Some("map"), None) => break,
                (None, _) => {}
                _ => return Err(err(ln, format!("unexpected header line `{line}` (expected type/height/width/map)"))),
            }
        }
        let height = height.ok_or_else(|| InputError::new(path, "header has no `height`"))?;
        let width = width.ok_or_else(|| InputError::new(path, "header has no `width`"))?;
        if height == 0 || width == 0 {
            return Err(InputError::new(path, "height and width must be positive"));
        }
        crate::limits::grid_cells(path, "height × width", height, width)?;
        let mut free = Vec::with_capacity(height * width);
        let mut rows = 0;
        for (ln, line) in lines {
            if rows == height {
                if line.trim().is_empty() {
                    continue;
                }
                return Err(err(ln, format!("more than the {height} grid rows the header declares")));
            }
            if line.chars().count() != width {
                return Err(err(ln, format!("grid row has {} cells, header says width {width}", line.chars().count())));
            }
            for ch in line.chars() {
                match ch {
                    '.' | 'G' | 'S' => free.push(true),
                    '@' | 'O' | 'T' | 'W' => free.push(false),
                    other => return Err(err(ln, format!("unknown terrain character `{other}`"))),
                }
            }
            rows += 1;
        }
        if rows != height {
            return Err(InputError::new(path, format!("grid has {rows} rows, header says height {height}")));
        }
        Ok(MovingAiMap { path: path.to_path_buf(), height, width, free })
    }

    /// Whether cell (row, col) is free.
    pub fn is_free(&self, row: usize, col: usize) -> bool {
        row < self.height && col < self.width && self.free[row * self.width + col]
    }

    /// The 4-connected unit-cost graph over the free cells.
    pub fn to_graph(&self) -> Graph {
        Graph::grid4(self.height, self.width, |r, c| self.free[r * self.width + c])
    }
}

/// One scenario row: an agent's start and goal cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenAgent {
    /// 1-based line in the `.scen` file (for error messages).
    pub line: usize,
    pub start_col: usize,
    pub start_row: usize,
    pub goal_col: usize,
    pub goal_row: usize,
    /// The file's optimal single-agent length (octile distance; informative only).
    pub optimal_length: f64,
}

/// A MovingAI `.scen` file. Row `i` is agent `i`; the first k rows form a k-agent instance.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub path: PathBuf,
    pub agents: Vec<ScenAgent>,
}

impl Scenario {
    /// Reads and parses a `.scen` file.
    pub fn load(path: impl AsRef<Path>) -> InputResult<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(path, format!("cannot read scenario file: {e}")))?;
        Self::parse(path, &text)
    }

    /// Parses `.scen` text; `path` only names the file in errors.
    pub fn parse(path: &Path, text: &str) -> InputResult<Self> {
        let mut agents = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let ln = i + 1;
            let line = line.trim_end_matches('\r');
            if line.trim().is_empty() || (ln == 1 && line.trim_start().starts_with("version")) {
                continue;
            }
            let fields: Vec<&str> = line.split('\t').collect();
            let fields = if fields.len() == 9 { fields } else { line.split_whitespace().collect() };
            if fields.len() != 9 {
                return Err(InputError::new(
                    path,
                    format!(
                        "line {ln}: expected 9 fields (bucket map width height sx sy gx gy length), found {}",
                        fields.len()
                    ),
                ));
            }
            let num = |idx: usize, name: &str| -> InputResult<usize> {
                fields[idx].trim().parse::<usize>().map_err(|_| {
                    InputError::new(
                        path,
                        format!("line {ln}: field `{name}` = `{}` is not a non-negative integer", fields[idx]),
                    )
                })
            };
            // Bucket and map size are not used, but a malformed value means a malformed file.
            num(0, "bucket")?;
            num(2, "map width")?;
            num(3, "map height")?;
            let optimal_length = fields[8].trim().parse::<f64>().map_err(|_| {
                InputError::new(path, format!("line {ln}: field `optimal length` = `{}` is not a number", fields[8]))
            })?;
            agents.push(ScenAgent {
                line: ln,
                start_col: num(4, "start x")?,
                start_row: num(5, "start y")?,
                goal_col: num(6, "goal x")?,
                goal_row: num(7, "goal y")?,
                optimal_length,
            });
        }
        Ok(Scenario { path: path.to_path_buf(), agents })
    }

    /// Start and goal vertices of the first `k` agents on `graph` (built from `map`). Errors name
    /// the scenario line when there are fewer than `k` rows, a cell is blocked/outside the map,
    /// two agents share a start, or a goal cannot be reached from its start on the map.
    pub fn instance(&self, map: &MovingAiMap, graph: &Graph, k: usize) -> InputResult<(Vec<usize>, Vec<usize>)> {
        if k > self.agents.len() {
            return Err(InputError::new(
                &self.path,
                format!("asked for {k} agents but the scenario has only {} rows", self.agents.len()),
            ));
        }
        let mut starts = Vec::with_capacity(k);
        let mut goals = Vec::with_capacity(k);
        for a in &self.agents[..k] {
            let cell = |row: usize, col: usize, what: &str| -> InputResult<usize> {
                if !map.is_free(row, col) {
                    return Err(InputError::new(
                        &self.path,
                        format!("line {}: {what} (x={col}, y={row}) is outside the map or blocked", a.line),
                    ));
                }
                Ok(graph.vertex_at_cell(row, col).expect("free cell has a vertex"))
            };
            starts.push(cell(a.start_row, a.start_col, "start")?);
            goals.push(cell(a.goal_row, a.goal_col, "goal")?);
        }
        let mut first_at = std::collections::HashMap::new();
        for (a, &s) in self.agents[..k].iter().zip(&starts) {
            if let Some(line) = first_at.insert(s, a.line) {
                return Err(InputError::new(
                    &self.path,
                    format!(
                        "line {}: start (x={}, y={}) is also the start of line {line}: agents must start apart",
                        a.line, a.start_col, a.start_row
                    ),
                ));
            }
        }
        let component = components(graph);
        for (a, (&s, &g)) in self.agents[..k].iter().zip(starts.iter().zip(&goals)) {
            if component[s] != component[g] {
                return Err(InputError::new(
                    &self.path,
                    format!(
                        "line {}: goal (x={}, y={}) cannot be reached from start (x={}, y={}) on {}",
                        a.line,
                        a.goal_col,
                        a.goal_row,
                        a.start_col,
                        a.start_row,
                        map.path.display()
                    ),
                ));
            }
        }
        Ok((starts, goals))
    }

    /// With goals blocking (agents stay at their goals), two of the first `k` agents may not
    /// share a goal; the error names both lines.
    pub fn check_goals_apart(&self, k: usize) -> InputResult<()> {
        let mut first_at = std::collections::HashMap::new();
        for a in self.agents.iter().take(k) {
            if let Some(line) = first_at.insert((a.goal_row, a.goal_col), a.line) {
                return Err(InputError::new(
                    &self.path,
                    format!(
                        "line {}: goal (x={}, y={}) is also the goal of line {line}: unsolvable while agents \
                         stay at their goals (--no-goal-blocking lets them leave)",
                        a.line, a.goal_col, a.goal_row
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Connected-component label of every vertex (moves are undirected on MovingAI grids).
fn components(graph: &Graph) -> Vec<usize> {
    let n = graph.num_vertices();
    let mut label = vec![usize::MAX; n];
    let mut stack = Vec::new();
    for root in 0..n {
        if label[root] != usize::MAX {
            continue;
        }
        label[root] = root;
        stack.push(root);
        while let Some(u) = stack.pop() {
            for (v, _) in graph.neighbors(u) {
                if label[v] == usize::MAX {
                    label[v] = root;
                    stack.push(v);
                }
            }
        }
    }
    label
}

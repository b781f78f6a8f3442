use super::lattice::NodeKey;

/// Node order of the reference: the iteration order of its point quadtree (root centre (0, 0),
/// 1000 m × 1000 m, leaf capacity 4, split on the 5th insertion, no merge on removal). The
/// network is permutation-equivariant, but beacon choice and guidepost tie-breaks follow this
/// order, so it is emulated exactly (orion-reference.md §4.7).
#[derive(Clone, Debug)]
pub struct QuadOrder {
    nodes: Vec<QNode>,
    len: usize,
}

#[derive(Clone, Debug)]
struct QNode {
    cx: f64,
    cy: f64,
    w: f64,
    h: f64,
    points: Vec<NodeKey>,
    /// UL, UR, LL, LR.
    children: Option<[u32; 4]>,
}

const CAPACITY: usize = 4;

#[inline]
fn xy(k: NodeKey) -> (f64, f64) {
    (k.0 as f64 * 4.0, k.1 as f64 * 4.0)
}

#[inline]
fn quadrant(cx: f64, cy: f64, p: (f64, f64)) -> usize {
    match (p.0 < cx, p.1 >= cy) {
        (true, true) => 0,
        (false, true) => 1,
        (true, false) => 2,
        (false, false) => 3,
    }
}

impl Default for QuadOrder {
    fn default() -> Self {
        Self::new()
    }
}

impl QuadOrder {
    pub fn new() -> Self {
        QuadOrder {
            nodes: vec![QNode { cx: 0.0, cy: 0.0, w: 1000.0, h: 1000.0, points: Vec::new(), children: None }],
            len: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn subdivide(&mut self, n: usize) {
        let (cx, cy, w, h) = (self.nodes[n].cx, self.nodes[n].cy, self.nodes[n].w, self.nodes[n].h);
        let (hw, hh) = (w / 2.0, h / 2.0);
        let (qw, qh) = (hw / 2.0, hh / 2.0);
        let centres = [(cx - qw, cy + qh), (cx + qw, cy + qh), (cx - qw, cy - qh), (cx + qw, cy - qh)];
        let base = self.nodes.len() as u32;
        for (x, y) in centres {
            self.nodes.push(QNode { cx: x, cy: y, w: hw, h: hh, points: Vec::new(), children: None });
        }
        let points = std::mem::take(&mut self.nodes[n].points);
        for p in points {
            let q = quadrant(cx, cy, xy(p));
            self.nodes[base as usize + q].points.push(p);
        }
        self.nodes[n].children = Some([base, base + 1, base + 2, base + 3]);
    }

    pub fn insert(&mut self, key: NodeKey) {
        let p = xy(key);
        let mut n = 0usize;
        loop {
            if self.nodes[n].points.len() + 1 > CAPACITY {
                self.subdivide(n);
            }
            match self.nodes[n].children {
                Some(ch) => n = ch[quadrant(self.nodes[n].cx, self.nodes[n].cy, p)] as usize,
                None => {
                    self.nodes[n].points.push(key);
                    self.len += 1;
                    return;
                }
            }
        }
    }

    pub fn remove(&mut self, key: NodeKey) {
        let p = xy(key);
        let mut n = 0usize;
        while let Some(ch) = self.nodes[n].children {
            n = ch[quadrant(self.nodes[n].cx, self.nodes[n].cy, p)] as usize;
        }
        if let Some(i) = self.nodes[n].points.iter().position(|&k| k == key) {
            self.nodes[n].points.remove(i);
            self.len -= 1;
        }
    }

    /// All keys in the reference's iteration order.
    pub fn ordered(&self) -> Vec<NodeKey> {
        let mut out = Vec::with_capacity(self.len);
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            out.extend_from_slice(&node.points);
            if let Some(ch) = node.children {
                for &c in ch.iter().rev() {
                    stack.push(c);
                }
            }
        }
        out
    }
}

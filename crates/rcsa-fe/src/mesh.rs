//! Structured mesh generators: a meshed box of hex8 solids and a straight beam line.

/// A structured box of `nx × ny × nz` hex8 elements.
#[derive(Debug, Clone)]
pub struct BoxMesh {
    /// Node ids and coordinates.
    pub nodes: Vec<(u64, [f64; 3])>,
    /// Element connectivity (standard hex8 node order).
    pub hexes: Vec<[u64; 8]>,
    /// Element divisions.
    pub divisions: [usize; 3],
    /// Lower corner.
    pub origin: [f64; 3],
    /// Edge lengths.
    pub size: [f64; 3],
}

/// A face of an axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Face {
    /// x = min.
    XMin,
    /// x = max.
    XMax,
    /// y = min.
    YMin,
    /// y = max.
    YMax,
    /// z = min.
    ZMin,
    /// z = max.
    ZMax,
}

impl BoxMesh {
    /// Meshes the box `[origin, origin + size]`; node ids start at `first_id` and run x fastest.
    pub fn new(origin: [f64; 3], size: [f64; 3], divisions: [usize; 3], first_id: u64) -> Self {
        let [nx, ny, nz] = divisions.map(|d| d.max(1));
        let id = |i: usize, j: usize, k: usize| first_id + (i + (nx + 1) * (j + (ny + 1) * k)) as u64;
        let mut nodes = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    let x = [
                        origin[0] + size[0] * i as f64 / nx as f64,
                        origin[1] + size[1] * j as f64 / ny as f64,
                        origin[2] + size[2] * k as f64 / nz as f64,
                    ];
                    nodes.push((id(i, j, k), x));
                }
            }
        }
        let mut hexes = Vec::with_capacity(nx * ny * nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    hexes.push([
                        id(i, j, k),
                        id(i + 1, j, k),
                        id(i + 1, j + 1, k),
                        id(i, j + 1, k),
                        id(i, j, k + 1),
                        id(i + 1, j, k + 1),
                        id(i + 1, j + 1, k + 1),
                        id(i, j + 1, k + 1),
                    ]);
                }
            }
        }
        Self {
            nodes,
            hexes,
            divisions: [nx, ny, nz],
            origin,
            size,
        }
    }

    /// Nodes whose coordinates satisfy `pred`.
    pub fn nodes_where(&self, pred: impl Fn([f64; 3]) -> bool) -> Vec<(u64, [f64; 3])> {
        self.nodes.iter().copied().filter(|&(_, x)| pred(x)).collect()
    }

    /// Nodes on one face.
    pub fn face(&self, face: Face) -> Vec<(u64, [f64; 3])> {
        let tol = 1e-9 * self.size.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        let (axis, at_max) = match face {
            Face::XMin => (0, false),
            Face::XMax => (0, true),
            Face::YMin => (1, false),
            Face::YMax => (1, true),
            Face::ZMin => (2, false),
            Face::ZMax => (2, true),
        };
        let v = self.origin[axis] + if at_max { self.size[axis] } else { 0.0 };
        self.nodes_where(|x| (x[axis] - v).abs() <= tol)
    }

    /// Nodes inside the axis-aligned box `[lo, hi]` (inclusive, with a small tolerance).
    pub fn nodes_in(&self, lo: [f64; 3], hi: [f64; 3]) -> Vec<(u64, [f64; 3])> {
        let tol = 1e-9 * self.size.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        self.nodes_where(|x| (0..3).all(|a| x[a] >= lo[a] - tol && x[a] <= hi[a] + tol))
    }

    /// The node nearest to `x`.
    pub fn nearest(&self, x: [f64; 3]) -> (u64, [f64; 3]) {
        let d2 = |p: [f64; 3]| (0..3).map(|a| (p[a] - x[a]).powi(2)).sum::<f64>();
        *self
            .nodes
            .iter()
            .min_by(|a, b| d2(a.1).total_cmp(&d2(b.1)))
            .expect("a box has nodes")
    }
}

/// A straight line of `n` two-node beam elements from `start` to `end`.
#[derive(Debug, Clone)]
pub struct BeamLine {
    /// Node ids and coordinates, from start to end.
    pub nodes: Vec<(u64, [f64; 3])>,
    /// Element connectivity.
    pub elements: Vec<[u64; 2]>,
}

impl BeamLine {
    /// A line of `n` elements; node ids start at `first_id`.
    pub fn new(start: [f64; 3], end: [f64; 3], n: usize, first_id: u64) -> Self {
        let n = n.max(1);
        let nodes: Vec<(u64, [f64; 3])> = (0..=n)
            .map(|i| {
                let t = i as f64 / n as f64;
                (
                    first_id + i as u64,
                    [0, 1, 2].map(|a| start[a] + t * (end[a] - start[a])),
                )
            })
            .collect();
        let elements = (0..n).map(|i| [nodes[i].0, nodes[i + 1].0]).collect();
        Self { nodes, elements }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_counts_and_faces() {
        let b = BoxMesh::new([0.0; 3], [1.0, 2.0, 3.0], [2, 3, 4], 1);
        assert_eq!(b.nodes.len(), 3 * 4 * 5);
        assert_eq!(b.hexes.len(), 24);
        assert_eq!(b.face(Face::ZMin).len(), 12);
        assert_eq!(b.face(Face::XMax).len(), 20);
        assert_eq!(b.nearest([1.0, 2.0, 3.0]).0, 60);
        let l = BeamLine::new([0.0; 3], [0.0, 0.0, 1.0], 4, 100);
        assert_eq!(l.nodes.len(), 5);
        assert_eq!(l.elements[3], [103, 104]);
    }
}

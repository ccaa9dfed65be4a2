//! Point labels of coupled receptances.
//!
//! rcsa-core labels each DOF by a `u64` point. Inside one substructure those are its own node
//! ids (the mesh's or the file's, any size below 2⁶³). A coupled result holds points of the
//! machine instead, told apart by [`Point`]: a contact's carriage or track virtual point, a
//! named point, or a track node carried as nodal DOFs between stages. [`PointLabels`] gives each
//! its label and tells the point of a label; nothing else makes one. Its invariants:
//!
//! - distinct points have distinct labels;
//! - node ids lie below [`NODE_IDS`] = 2⁶³ and every label at or above it, so a projection's
//!   virtual points and the node DOFs it keeps (still under their node ids) never share a label;
//! - a named point's and a contact point's label depend on its index alone (counted down from
//!   the top of `u64`), so two machines with the same points label their results alike.

use crate::build::Substructure;
use crate::error::Result;
use crate::resolved::{ContactId, NamedId, SubId};
use crate::validate::Machine;

/// A point of a coupled result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Point {
    /// A contact's carriage virtual point.
    Carriage(ContactId),
    /// A contact's track virtual point (its window).
    Track(ContactId),
    /// A named point.
    Named(NamedId),
    /// Node `node` of substructure `sub`, kept as nodal DOFs between stages (a track merged
    /// before a later contact on it is coupled).
    TrackNode {
        /// The substructure.
        sub: SubId,
        /// Its node id.
        node: u64,
    },
}

/// Node ids of substructures lie below this; coupled points' labels at or above it.
pub const NODE_IDS: u64 = 1 << 63;

/// Named point i is `u64::MAX − i`, for i below this.
const NAMED: u64 = 1 << 32;

/// Contact k's carriage point is `CONTACTS_TOP − 2k` and its track point the label below, for
/// 2k below [`NAMED`]; track nodes start at [`NODE_IDS`] and end below the contacts' labels.
const CONTACTS_TOP: u64 = u64::MAX - NAMED;

/// The labels of a machine's points (see the module docs for the invariants).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PointLabels {
    contacts: u64,
    named: u64,
    /// First label of each substructure's track nodes, and its largest node id.
    track_nodes: Vec<(u64, u64)>,
}

impl PointLabels {
    /// The labels of machine `m`'s points with its built `subs`. Fails when a node id is 2⁶³ or
    /// more, or the substructures' node ids together span more than the labels have room for.
    pub fn new(m: &Machine, subs: &[Substructure]) -> Result<Self> {
        let tops: Vec<u64> = subs
            .iter()
            .map(|s| s.nodes.iter().chain(&s.solid_nodes).map(|n| n.0).max().unwrap_or(0))
            .collect();
        Self::for_nodes(&tops, m.contact_ids().len(), m.named_ids().len(), m.source())
    }

    /// [`PointLabels::new`] from each substructure's largest node id and the numbers of
    /// contacts and named points; `file` names the description in errors.
    pub fn for_nodes(tops: &[u64], contacts: usize, named: usize, file: &str) -> Result<Self> {
        let refuse = |path: String, message: String| Err(crate::pose::problem(file, path, message));
        let (contacts, named) = (contacts as u64, named as u64);
        if named >= NAMED || contacts >= NAMED / 2 {
            return refuse(
                "points".into(),
                format!("{named} named points and {contacts} contacts: at most 2³² − 1 and 2³¹ − 1"),
            );
        }
        let floor = CONTACTS_TOP - 2 * contacts;
        let mut next = NODE_IDS;
        let mut track_nodes = Vec::with_capacity(tops.len());
        for (s, &top) in tops.iter().enumerate() {
            if top >= NODE_IDS {
                return refuse(
                    format!("substructures[{s}]"),
                    format!("node id {top} is 2⁶³ or more; renumber the nodes (file_frame.node_offset)"),
                );
            }
            track_nodes.push((next, top));
            next = match next.checked_add(top + 1) {
                Some(n) if n <= floor => n,
                _ => {
                    return refuse(
                        format!("substructures[{s}]"),
                        "the substructures' node ids span more than 2⁶³ − 2³³ together; renumber the nodes \
                         (file_frame.node_offset)"
                            .into(),
                    )
                }
            };
        }
        Ok(Self {
            contacts,
            named,
            track_nodes,
        })
    }

    /// Contact k's carriage point (k: a contact of the machine these labels were made for).
    pub fn carriage(&self, k: ContactId) -> u64 {
        debug_assert!((k.index() as u64) < self.contacts);
        CONTACTS_TOP - 2 * k.index() as u64
    }

    /// Contact k's track point (k: as for [`PointLabels::carriage`]).
    pub fn track(&self, k: ContactId) -> u64 {
        self.carriage(k) - 1
    }

    /// Named point i (i: a named point of the machine these labels were made for).
    pub fn named(&self, i: NamedId) -> u64 {
        debug_assert!((i.index() as u64) < self.named);
        u64::MAX - i.index() as u64
    }

    /// Node `node` of substructure `sub` as a track node (`node`: one of that substructure's).
    pub fn track_node(&self, sub: SubId, node: u64) -> u64 {
        debug_assert!(self.track_nodes.get(sub.index()).is_some_and(|&(_, top)| node <= top));
        self.track_nodes[sub.index()].0 + node
    }

    /// The label of `p`, or `None` for a point the machine does not have (an index past its
    /// contacts, named points or substructures, or a node id above its substructure's).
    pub fn label(&self, p: Point) -> Option<u64> {
        match p {
            Point::Carriage(k) => ((k.index() as u64) < self.contacts).then(|| self.carriage(k)),
            Point::Track(k) => ((k.index() as u64) < self.contacts).then(|| self.track(k)),
            Point::Named(i) => ((i.index() as u64) < self.named).then(|| self.named(i)),
            Point::TrackNode { sub, node } => {
                let &(_, top) = self.track_nodes.get(sub.index())?;
                (node <= top).then(|| self.track_node(sub, node))
            }
        }
    }

    /// The point a label stands for, or `None` for a node id (below [`NODE_IDS`]) or a label
    /// of no point.
    pub fn point(&self, label: u64) -> Option<Point> {
        if label > CONTACTS_TOP {
            let i = u64::MAX - label;
            return (i < self.named).then_some(Point::Named(NamedId::new(i as usize)));
        }
        let down = CONTACTS_TOP - label;
        if down < 2 * self.contacts {
            let k = ContactId::new((down / 2) as usize);
            return Some(if down.is_multiple_of(2) {
                Point::Carriage(k)
            } else {
                Point::Track(k)
            });
        }
        self.track_nodes
            .iter()
            .enumerate()
            .find(|(_, &(first, top))| label >= first && label - first <= top)
            .map(|(sub, &(first, _))| Point::TrackNode {
                sub: SubId::new(sub),
                node: label - first,
            })
    }

    /// Whether `label` is a track node's.
    pub fn is_track_node(&self, label: u64) -> bool {
        matches!(self.point(label), Some(Point::TrackNode { .. }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// Every point of a small machine (track nodes: both ends of each range and some between),
    /// with its label.
    fn all(labels: &PointLabels, tops: &[u64], contacts: usize, named: usize) -> Vec<(Point, u64)> {
        let mut points: Vec<Point> = ContactId::all(contacts)
            .flat_map(|k| [Point::Carriage(k), Point::Track(k)])
            .collect();
        points.extend(NamedId::all(named).map(Point::Named));
        for (sub, &top) in SubId::all(tops.len()).zip(tops) {
            for node in [0, 1, top / 3, top / 2, top.saturating_sub(1), top] {
                let p = Point::TrackNode { sub, node };
                if node <= top && !points.contains(&p) {
                    points.push(p);
                }
            }
        }
        points.into_iter().map(|p| (p, labels.label(p).unwrap())).collect()
    }

    #[test]
    fn labels_are_distinct_above_every_node_id_and_invert() {
        for (tops, contacts, named) in [
            (vec![441, 1_200], 7, 2),
            (vec![1_000_000, 5], 3, 1),
            (vec![50_000_000, 49_999_000, 0], 12, 4),
            (vec![0], 1, 0),
            (vec![NODE_IDS - (1 << 34)], 2, 3),
        ] {
            let labels = PointLabels::for_nodes(&tops, contacts, named, "m.yaml").unwrap();
            let mut seen = HashMap::new();
            for (p, l) in all(&labels, &tops, contacts, named) {
                assert!(l >= NODE_IDS, "{p:?}: label {l} is a node id's");
                assert_eq!(labels.point(l), Some(p), "label {l}");
                if let Some(q) = seen.insert(l, p) {
                    panic!("{p:?} and {q:?} share label {l}");
                }
                assert_eq!(labels.is_track_node(l), matches!(p, Point::TrackNode { .. }));
            }
            // Points the machine does not have have no label; node ids stand for no point.
            assert_eq!(labels.label(Point::Carriage(ContactId::new(contacts))), None);
            assert_eq!(labels.label(Point::Named(NamedId::new(named))), None);
            assert_eq!(
                labels.label(Point::TrackNode {
                    sub: SubId::new(tops.len()),
                    node: 0
                }),
                None
            );
            assert_eq!(
                labels.label(Point::TrackNode {
                    sub: SubId::new(0),
                    node: tops[0] + 1
                }),
                None
            );
            assert_eq!(labels.point(tops[0]), None);
        }
    }

    #[test]
    fn named_and_contact_labels_do_not_depend_on_the_node_ids() {
        let a = PointLabels::for_nodes(&[441, 1_200], 7, 2, "a.yaml").unwrap();
        let b = PointLabels::for_nodes(&[50_000_000, 3], 7, 2, "b.yaml").unwrap();
        for i in NamedId::all(2) {
            assert_eq!(a.named(i), b.named(i));
        }
        for k in ContactId::all(7) {
            assert_eq!((a.carriage(k), a.track(k)), (b.carriage(k), b.track(k)));
        }
    }

    #[test]
    fn node_ids_from_two_to_the_63_are_refused_not_wrapped() {
        let e = PointLabels::for_nodes(&[5, NODE_IDS], 2, 1, "m.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.yaml") && e.contains("substructures[1]") && e.contains("2⁶³ or more"),
            "{e}"
        );
        let e = PointLabels::for_nodes(&[NODE_IDS / 2, NODE_IDS / 2], 1, 0, "m.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("span more than"), "{e}");
    }
}

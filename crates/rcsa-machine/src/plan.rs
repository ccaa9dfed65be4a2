//! The planner: an ordered list of coupling stages, each with the contacts it couples, the axes
//! its result depends on and the DOFs it keeps for later stages and outputs.
//!
//! Default strategy: group contacts by the axes their coupling depends on (those moving the two
//! bodies relative to each other, plus rotary axes turning either), then order the groups
//! greedily so that each stage's result depends on as few axes as possible. Position-invariant
//! groups (bolted joints) come first and are computed once per sweep, single-axis branches are
//! merged before they meet the rest, and a closed loop's contacts (same axes) share a stage.

use std::collections::BTreeSet;

use serde::Serialize;

use crate::error::{MachineError, Problem, Result};
use crate::resolved::{AxisId, ContactId, SubId};
use crate::validate::Machine;

/// One coupling stage.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Stage {
    /// The contacts it couples.
    pub contacts: Vec<ContactId>,
    /// Contact names (for printing).
    pub contact_names: Vec<String>,
    /// Axes the stage's result depends on (its own contacts' and its inputs').
    pub depends_on: Vec<String>,
    /// Names of the substructures merged by the end of this stage (the cluster it produces).
    pub substructures: Vec<String>,
    /// The same substructures.
    pub members: Vec<SubId>,
}

/// A coupling plan.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Plan {
    /// Stages in execution order.
    pub stages: Vec<Stage>,
}

/// Axes on the path from substructure `s` to the base.
fn path_axes(m: &Machine, s: SubId) -> BTreeSet<AxisId> {
    let mut axes = BTreeSet::new();
    let mut cur = Some(s);
    while let Some(c) = cur {
        let p = m.placement(c);
        axes.extend(p.axis);
        cur = p.parent;
    }
    axes
}

/// Axes a contact's coupling depends on: those that move its two bodies relative to each other
/// (they move the window over the track) and the rotary axes that turn either body (they turn
/// receptances in the machine frame). Translating both bodies together changes nothing.
fn contact_axes(m: &Machine, k: ContactId) -> BTreeSet<AxisId> {
    let c = m.contact(k);
    let (a, b) = (path_axes(m, c.carriage), path_axes(m, c.track));
    let mut d: BTreeSet<AxisId> = a.symmetric_difference(&b).copied().collect();
    d.extend(a.union(&b).copied().filter(|&x| m.axis(x).is_rotary()));
    d
}

/// Checks that `p` is `m`'s plan (what [`plan`] gives: the stages index the machine's contacts,
/// so one made for another machine would couple the wrong ones or index past them).
pub(crate) fn check_plan(m: &Machine, p: &Plan) -> Result<()> {
    if *p == plan(m)? {
        return Ok(());
    }
    Err(MachineError::Invalid(vec![Problem {
        file: m.source().into(),
        path: "stages".into(),
        line: None,
        message: "the plan given is not this machine's: make it with `plan::plan` from the machine \
                  (a custom order belongs in the description's `stages`)"
            .into(),
    }]))
}

/// Groups of substructures merged so far: each substructure's representative and the axes its
/// group's result depends on.
struct Clusters {
    rep: Vec<SubId>,
    deps: Vec<BTreeSet<AxisId>>,
}

impl Clusters {
    fn new(m: &Machine) -> Self {
        Self {
            rep: m.substructure_ids().collect(),
            deps: vec![BTreeSet::new(); m.substructure_ids().len()],
        }
    }

    /// The representatives of the groups `contacts` join.
    fn joined(&self, m: &Machine, contacts: &[ContactId]) -> BTreeSet<SubId> {
        contacts
            .iter()
            .flat_map(|&k| [m.contact(k).carriage, m.contact(k).track])
            .map(|s| self.rep[s.index()])
            .collect()
    }

    /// The axes the result of coupling `contacts` depends on: theirs and their groups'.
    fn result_axes(&self, m: &Machine, contacts: &[ContactId]) -> BTreeSet<AxisId> {
        let mut d: BTreeSet<AxisId> = contacts.iter().flat_map(|&k| contact_axes(m, k)).collect();
        for rep in self.joined(m, contacts) {
            d.extend(self.deps[rep.index()].iter().copied());
        }
        d
    }

    /// Couples `contacts`: their groups become one, represented by its first member. Returns
    /// the representative.
    fn merge(&mut self, m: &Machine, contacts: &[ContactId]) -> Option<SubId> {
        let d = self.result_axes(m, contacts);
        let members = self.joined(m, contacts);
        let rep = *members.first()?;
        for r in self.rep.iter_mut() {
            if members.contains(r) {
                *r = rep;
            }
        }
        self.deps[rep.index()] = d;
        Some(rep)
    }
}

/// The plan: the file's `stages` override if given, else the default strategy.
pub fn plan(m: &Machine) -> Result<Plan> {
    let groups: Vec<Vec<ContactId>> = match m.stage_override() {
        Some(stages) => stages.to_vec(),
        None => {
            let mut by_deps: Vec<(BTreeSet<AxisId>, Vec<ContactId>)> = Vec::new();
            for k in m.contact_ids() {
                let d = contact_axes(m, k);
                match by_deps.iter_mut().find(|g| g.0 == d) {
                    Some(g) => g.1.push(k),
                    None => by_deps.push((d, vec![k])),
                }
            }
            greedy_order(m, by_deps.into_iter().map(|g| g.1).collect())
        }
    };
    let not_joined = || {
        MachineError::Invalid(vec![Problem {
            file: m.source().into(),
            path: "stages".into(),
            line: None,
            message: "the stages do not join every substructure into one assembly".into(),
        }])
    };
    let mut clusters = Clusters::new(m);
    let mut stages = Vec::new();
    for contacts in groups {
        let rep = clusters.merge(m, &contacts).ok_or_else(not_joined)?;
        let members: Vec<SubId> = m
            .substructure_ids()
            .filter(|s| clusters.rep[s.index()] == rep)
            .collect();
        stages.push(Stage {
            contact_names: contacts.iter().map(|&k| m.contact_spec(k).name.clone()).collect(),
            contacts,
            depends_on: clusters.deps[rep.index()]
                .iter()
                .map(|&a| m.axis_name(a).to_string())
                .collect(),
            substructures: members.iter().map(|&s| m.substructure(s).name.clone()).collect(),
            members,
        });
    }
    if clusters.rep.iter().any(|&r| r != clusters.rep[0]) {
        return Err(not_joined());
    }
    Ok(Plan { stages })
}

/// Orders groups so that each step produces the result with the fewest axes: merging a
/// single-axis branch before it meets the rest keeps its result cacheable per value of that axis.
fn greedy_order(m: &Machine, mut groups: Vec<Vec<ContactId>>) -> Vec<Vec<ContactId>> {
    let mut clusters = Clusters::new(m);
    let mut order = Vec::new();
    while let Some(best) = (0..groups.len()).min_by_key(|&i| (clusters.result_axes(m, &groups[i]).len(), groups[i][0]))
    {
        let g = groups.remove(best);
        clusters.merge(m, &g);
        order.push(g);
    }
    order
}

impl Plan {
    /// Human-readable plan.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for (i, st) in self.stages.iter().enumerate() {
            let deps = if st.depends_on.is_empty() {
                "position-invariant".to_string()
            } else {
                format!("depends on {}", st.depends_on.join(", "))
            };
            s.push_str(&format!(
                "stage {}: couple {} ({deps}) -> [{}]\n",
                i + 1,
                st.contact_names.join(", "),
                st.substructures.join(", ")
            ));
        }
        s
    }

    /// The plan as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a plan always serialises")
    }
}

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
use crate::validate::Machine;

/// One coupling stage.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Stage {
    /// Indices into the machine's contacts.
    pub contacts: Vec<usize>,
    /// Contact names (for printing).
    pub contact_names: Vec<String>,
    /// Axes the stage's result depends on (its own contacts' and its inputs').
    pub depends_on: Vec<String>,
    /// Substructures merged by the end of this stage (the cluster the stage produces).
    pub substructures: Vec<String>,
}

/// A coupling plan.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Plan {
    /// Stages in execution order.
    pub stages: Vec<Stage>,
}

/// Axes on the path from substructure `s` to the base.
fn path_axes(m: &Machine, s: usize) -> BTreeSet<usize> {
    let mut axes = BTreeSet::new();
    let mut cur = Some(s);
    while let Some(c) = cur {
        if let Some(a) = m.axis_of[c] {
            axes.insert(a);
        }
        cur = m.parent[c];
    }
    axes
}

/// Axes a contact's coupling depends on: those that move its two bodies relative to each other
/// (they move the window over the track) and the rotary axes that turn either body (they turn
/// receptances in the machine frame). Translating both bodies together changes nothing.
fn contact_axes(m: &Machine, k: usize) -> BTreeSet<usize> {
    let c = &m.file.contacts[k];
    let (a, b) = (
        path_axes(m, sub_index(m, &c.carriage.substructure)),
        path_axes(m, sub_index(m, &c.track.substructure)),
    );
    let mut d: BTreeSet<usize> = a.symmetric_difference(&b).copied().collect();
    d.extend(a.union(&b).copied().filter(|&x| m.file.axes[x].rotary.is_some()));
    d
}

fn sub_index(m: &Machine, name: &str) -> usize {
    m.file
        .substructures
        .iter()
        .position(|s| s.name == name)
        .expect("validated")
}

/// Checks that `p` is `m`'s plan (what [`plan`] gives: the stages index the machine's contacts,
/// so one made for another machine would couple the wrong ones or index past them).
pub(crate) fn check_plan(m: &Machine, p: &Plan, file: &str) -> Result<()> {
    if *p == plan(m)? {
        return Ok(());
    }
    Err(MachineError::Invalid(vec![Problem {
        file: file.into(),
        path: "stages".into(),
        line: None,
        message: "the plan given is not this machine's: make it with `plan::plan` from the machine \
                  (a custom order belongs in the description's `stages`)"
            .into(),
    }]))
}

/// The plan: the file's `stages` override if given, else the default strategy.
pub fn plan(m: &Machine) -> Result<Plan> {
    let f = &m.file;
    let groups: Vec<Vec<usize>> = match &f.stages {
        Some(stages) => stages
            .iter()
            .map(|st| {
                st.contacts
                    .iter()
                    .map(|c| f.contacts.iter().position(|x| &x.name == c).expect("validated"))
                    .collect()
            })
            .collect(),
        None => {
            let mut by_deps: Vec<(BTreeSet<usize>, Vec<usize>)> = Vec::new();
            for k in 0..f.contacts.len() {
                let d = contact_axes(m, k);
                match by_deps.iter_mut().find(|g| g.0 == d) {
                    Some(g) => g.1.push(k),
                    None => by_deps.push((d, vec![k])),
                }
            }
            greedy_order(m, by_deps.into_iter().map(|g| g.1).collect())
        }
    };
    // Track clusters (union-find by representative) and cumulative dependencies.
    let n = f.substructures.len();
    let mut cluster: Vec<usize> = (0..n).collect();
    let mut deps: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    let mut stages = Vec::new();
    for contacts in groups {
        let mut d = BTreeSet::new();
        let mut members = BTreeSet::new();
        for &k in &contacts {
            let c = &f.contacts[k];
            d.extend(contact_axes(m, k));
            for s in [
                sub_index(m, &c.carriage.substructure),
                sub_index(m, &c.track.substructure),
            ] {
                members.insert(cluster[s]);
            }
        }
        for &rep in &members {
            d.extend(deps[rep].iter().copied());
        }
        let rep = *members.iter().next().expect("a stage has contacts");
        for s in 0..n {
            if members.contains(&cluster[s]) {
                cluster[s] = rep;
            }
        }
        deps[rep] = d.clone();
        stages.push(Stage {
            contact_names: contacts.iter().map(|&k| f.contacts[k].name.clone()).collect(),
            contacts,
            depends_on: d.iter().map(|&a| f.axes[a].name.clone()).collect(),
            substructures: (0..n)
                .filter(|&s| cluster[s] == rep)
                .map(|s| f.substructures[s].name.clone())
                .collect(),
        });
    }
    if (0..n).any(|s| cluster[s] != cluster[0]) {
        return Err(MachineError::Invalid(vec![Problem {
            file: String::new(),
            path: "stages".into(),
            line: None,
            message: "the stages do not join every substructure into one assembly".into(),
        }]));
    }
    Ok(Plan { stages })
}

/// Orders groups so that each step produces the result with the fewest axes: merging a
/// single-axis branch before it meets the rest keeps its result cacheable per value of that axis.
fn greedy_order(m: &Machine, mut groups: Vec<Vec<usize>>) -> Vec<Vec<usize>> {
    let n = m.file.substructures.len();
    let mut cluster: Vec<usize> = (0..n).collect();
    let mut deps: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    let mut order = Vec::new();
    while !groups.is_empty() {
        let result = |g: &Vec<usize>| {
            let mut d = BTreeSet::new();
            for &k in g {
                let c = &m.file.contacts[k];
                d.extend(contact_axes(m, k));
                for s in [
                    sub_index(m, &c.carriage.substructure),
                    sub_index(m, &c.track.substructure),
                ] {
                    d.extend(deps[cluster[s]].iter().copied());
                }
            }
            d
        };
        let best = (0..groups.len())
            .min_by_key(|&i| (result(&groups[i]).len(), groups[i][0]))
            .expect("non-empty");
        let g = groups.remove(best);
        let d = result(&g);
        let members: BTreeSet<usize> = g
            .iter()
            .flat_map(|&k| {
                let c = &m.file.contacts[k];
                [
                    sub_index(m, &c.carriage.substructure),
                    sub_index(m, &c.track.substructure),
                ]
            })
            .map(|s| cluster[s])
            .collect();
        let rep = *members.iter().next().expect("a group has contacts");
        for s in 0..n {
            if members.contains(&cluster[s]) {
                cluster[s] = rep;
            }
        }
        deps[rep] = d;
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

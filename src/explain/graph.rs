//! The option graph of a trained agent: which option follows which, in
//! which observations, and what each option does.
//!
//! Nodes are ∅ (the start of an episode) and the options. An edge ω → ω′ is
//! labelled with the observations in which the top level starts ω′ after ω
//! ended, each with its probability; each option node lists, by
//! observation, its most likely action and its probability of ending after
//! acting there. The situations shown are those the trained policy meets
//! (its behaviour record, [`Behaviour`]); their probabilities are the
//! policy's own for a memoryless agent in a discrete environment (read from
//! its network, [`Decisions`]), and the frequencies of the record
//! otherwise (an LSTM, whose choice depends on more than the previous
//! option, or continuous observations shown by their coarse labels).
//!
//! The graph is written as DOT ([`OptionGraph::dot`]) for Graphviz users;
//! `draw.rs` lays the same DOT out and draws it as SVG or PNG.

use crate::evaluate::Decisions;
use crate::experiment::behaviour::Behaviour;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Edges' observations under this probability are left out by default.
pub const MIN_PROB: f64 = 0.05;

/// A node: ∅ or an option.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// The option's name, or `∅`.
    pub name: String,
    /// `(observation, most likely action, its probability, P(end after it))`
    /// in each observation the option acts in.
    pub acts: Vec<(String, String, f64, f64)>,
}

/// Observations listed on one line of a node's label.
const PER_LINE: usize = 3;

impl Node {
    /// The node's label below its name: the observations grouped by what
    /// the option does there, `action p, ends q in: x, y, z`, a few per line.
    pub fn act_lines(&self) -> Vec<String> {
        let mut groups: Vec<(String, Vec<&str>)> = vec![];
        for (x, a, p, end) in &self.acts {
            let what = format!("{a} {p:.2}, ends {end:.2}");
            match groups.iter_mut().find(|(w, _)| *w == what) {
                Some((_, xs)) => xs.push(x),
                None => groups.push((what, vec![x])),
            }
        }
        let mut lines = vec![];
        for (what, xs) in groups {
            for (i, chunk) in xs.chunks(PER_LINE).enumerate() {
                let head = if i == 0 { format!("{what} in: ") } else { "    ".to_string() };
                lines.push(format!("{head}{}", chunk.join(", ")));
            }
        }
        lines
    }
}

/// An edge ω → ω′ (node indices: 0 is ∅, option k is k + 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    /// The node that ended (0: ∅, the start).
    pub from: usize,
    /// The option started.
    pub to: usize,
    /// `(observation, probability)` of starting `to` there after `from`.
    pub when: Vec<(String, f64)>,
}

/// The option graph.
#[derive(Clone, Debug, PartialEq)]
pub struct OptionGraph {
    /// Title: experiment / agent / run.
    pub title: String,
    /// ∅ first, then the options.
    pub nodes: Vec<Node>,
    /// Edges with at least one observation at or above the threshold.
    pub edges: Vec<Edge>,
    /// Edges whose every observation fell under the threshold.
    pub dropped: usize,
    /// Where the probabilities come from: `"policy"` or `"behaviour"`.
    pub source: &'static str,
}

impl OptionGraph {
    /// The graph of the situations met in `behaviour`, with the policy's
    /// probabilities from `decisions` where given (observation rows are then
    /// observation index + 1), else the record's frequencies; observations
    /// of an edge under `min_prob` are left out, and edges left with none
    /// are counted in [`OptionGraph::dropped`].
    pub fn new(title: String, behaviour: &Behaviour, decisions: Option<&Decisions>, min_prob: f64) -> OptionGraph {
        let b = behaviour;
        // (previous + 1, option + 1) -> [(row, probability)].
        let mut edges: BTreeMap<(usize, usize), Vec<(usize, f64)>> = BTreeMap::new();
        // (row, previous + 1) -> total count, for frequencies.
        let mut totals: BTreeMap<(usize, usize), u64> = BTreeMap::new();
        for &(row, prev, _, c) in &b.top {
            *totals.entry((row, prev)).or_default() += c;
        }
        for &(row, prev, option, c) in &b.top {
            let p = match decisions {
                Some(d) if row > 0 => d.top[row - 1][prev].as_ref().map_or(0.0, |t| t[option]),
                _ => c as f64 / totals[&(row, prev)] as f64,
            };
            edges.entry((prev, option + 1)).or_default().push((row, p));
        }
        let mut dropped = 0;
        let mut kept = vec![];
        for ((from, to), when) in edges {
            let when: Vec<(String, f64)> =
                when.into_iter().filter(|&(_, p)| p >= min_prob).map(|(r, p)| (b.observations[r].clone(), p)).collect();
            if when.is_empty() {
                dropped += 1;
            } else {
                kept.push(Edge { from, to, when });
            }
        }
        let mut nodes = vec![Node { name: "∅".into(), acts: vec![] }];
        nodes.extend(b.options.iter().map(|name| Node { name: name.clone(), acts: vec![] }));
        // (option, row) -> (action -> count, ends).
        let mut steps: BTreeMap<(usize, usize), (Vec<u64>, u64)> = BTreeMap::new();
        for &(o, row, a, c, e) in &b.steps {
            let s = steps.entry((o, row)).or_insert_with(|| (vec![0; b.actions.len()], 0));
            s.0[a] += c;
            s.1 += e;
        }
        for ((o, row), (counts, ends)) in steps {
            let (action, p, end) = match decisions {
                Some(d) if row > 0 && !d.step[o][row - 1].is_empty() => {
                    let s = &d.step[o][row - 1];
                    let &(a, pa, _) = s.iter().max_by(|x, y| x.1.total_cmp(&y.1)).expect("non-empty");
                    (a, pa, s.iter().map(|&(_, pa, pe)| pa * pe).sum())
                }
                _ => {
                    let total: u64 = counts.iter().sum();
                    let (a, &c) =
                        counts.iter().enumerate().max_by_key(|&(a, &c)| (c, std::cmp::Reverse(a))).expect("actions");
                    (a, c as f64 / total as f64, ends as f64 / total as f64)
                }
            };
            nodes[o + 1].acts.push((b.observations[row].clone(), b.actions[action].clone(), p, end));
        }
        let source = if decisions.is_some() { "policy" } else { "behaviour" };
        OptionGraph { title, nodes, edges: kept, dropped, source }
    }

    /// The graph in Graphviz's DOT language: `dot -Tsvg` draws it.
    pub fn dot(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "// {}", self.title);
        let _ = writeln!(
            s,
            "// edges: the observations where the top level starts the option after the one that ended, with their \
             probability ({}); {} edge(s) under the threshold left out",
            self.source, self.dropped
        );
        let _ = writeln!(s, "digraph options {{");
        let _ = writeln!(s, "  rankdir=LR;");
        let _ = writeln!(s, "  node [shape=box, fontname=\"DejaVu Sans\", fontsize=14];");
        let _ = writeln!(s, "  edge [fontname=\"DejaVu Sans\", fontsize=12];");
        for (k, node) in self.nodes.iter().enumerate() {
            // Nodes nothing reaches and that start nothing are left out.
            if k > 0 && !self.edges.iter().any(|e| e.from == k || e.to == k) {
                continue;
            }
            if k == 0 {
                let _ = writeln!(s, "  n0 [label=\"∅\", shape=circle];");
                continue;
            }
            let mut label = escape(&node.name);
            for line in node.act_lines() {
                let _ = write!(label, "\\n{}", escape(&line));
            }
            let _ = writeln!(s, "  n{k} [label=\"{label}\"];");
        }
        for e in &self.edges {
            let label: Vec<String> = e.when.iter().map(|(x, p)| format!("{} {:.2}", escape(x), p)).collect();
            let _ = writeln!(s, "  n{} -> n{} [label=\"{}\"];", e.from, e.to, label.join("\\n"));
        }
        s.push_str("}\n");
        s
    }
}

/// A label's text inside DOT's double quotes.
fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::behaviour::BEHAVIOUR_FORMAT;

    /// Two options over two observations: `a` starts at ∅ in x (3 of 4
    /// times) and y; after `a`, `b` always starts in y; after `b`, `a` or `b`
    /// in x, `b` only 1 time in 40.
    fn behaviour() -> Behaviour {
        Behaviour {
            format: BEHAVIOUR_FORMAT.into(),
            episodes: 4,
            options: vec!["a".into(), "b".into()],
            actions: vec!["left".into(), "right".into()],
            observations: vec!["–".into(), "x".into(), "y".into()],
            top: vec![(1, 0, 0, 3), (2, 0, 0, 1), (2, 1, 1, 5), (1, 2, 0, 39), (1, 2, 1, 1)],
            steps: vec![(0, 1, 0, 6, 6), (0, 1, 1, 2, 0), (1, 2, 1, 4, 1)],
            arguments: vec![],
        }
    }

    #[test]
    fn frequencies_of_the_record_label_the_edges_and_nodes() {
        let g = OptionGraph::new("t".into(), &behaviour(), None, MIN_PROB);
        assert_eq!(g.source, "behaviour");
        let edge = |from, to| g.edges.iter().find(|e| e.from == from && e.to == to).map(|e| e.when.clone());
        assert_eq!(edge(0, 1), Some(vec![("x".to_string(), 1.0), ("y".to_string(), 1.0)]));
        assert_eq!(edge(1, 2), Some(vec![("y".to_string(), 1.0)]));
        assert_eq!(edge(2, 1), Some(vec![("x".to_string(), 39.0 / 40.0)]));
        // b after b in x is 1/40 < 0.05: the edge is dropped and counted.
        assert_eq!(edge(2, 2), None);
        assert_eq!(g.dropped, 1);
        // a in x: left 6 of 8 times, ended 6 of 8.
        assert_eq!(g.nodes[1].acts, vec![("x".to_string(), "left".to_string(), 0.75, 0.75)]);
        assert_eq!(g.nodes[2].act_lines(), vec!["right 1.00, ends 0.25 in: y".to_string()]);
        let g0 = OptionGraph::new("t".into(), &behaviour(), None, 0.0);
        assert_eq!((g0.dropped, g0.edges.len()), (0, 4));
    }

    #[test]
    fn the_policy_gives_the_probabilities_where_it_is_known() {
        // top[x][previous + 1] over (a, b); step[ω][x] = (action, P, P(end)).
        let d = Decisions {
            names: vec!["a".into(), "b".into()],
            top: vec![
                vec![Some(vec![0.9, 0.1]), None, Some(vec![0.6, 0.4])],
                vec![Some(vec![1.0, 0.0]), Some(vec![0.0, 1.0]), None],
            ],
            step: vec![vec![vec![(0, 0.7, 1.0), (1, 0.3, 0.0)], vec![]], vec![vec![], vec![(1, 1.0, 0.5)]]],
        };
        let g = OptionGraph::new("t".into(), &behaviour(), Some(&d), MIN_PROB);
        assert_eq!(g.source, "policy");
        let edge = |from, to| g.edges.iter().find(|e| e.from == from && e.to == to).map(|e| e.when.clone());
        assert_eq!(edge(0, 1), Some(vec![("x".to_string(), 0.9), ("y".to_string(), 1.0)]));
        assert_eq!(edge(2, 2), Some(vec![("x".to_string(), 0.4)]));
        assert_eq!(g.dropped, 0);
        // P(end) = Σ_a P(a) P(end | a) = 0.7.
        assert_eq!(g.nodes[1].acts, vec![("x".to_string(), "left".to_string(), 0.7, 0.7)]);
    }

    #[test]
    fn dot_names_every_edge_and_escapes_labels() {
        let mut b = behaviour();
        b.observations[1] = "say \"hi\"".into();
        let dot = OptionGraph::new("t".into(), &b, None, 0.0).dot();
        assert!(dot.contains("n0 -> n1 [label=\"say \\\"hi\\\" 1.00\\ny 1.00\"];"), "{dot}");
        assert!(dot.contains("n2 -> n2 [label=\"say \\\"hi\\\" 0.03\"];"), "{dot}");
        assert!(dot.contains("n1 [label=\"a\\nleft 0.75, ends 0.75 in: say \\\"hi\\\"\"];"), "{dot}");
        assert!(dot.trim_end().ends_with('}'));
    }

    /// A node's label groups the observations where the option does the
    /// same, in the order met, three a line; the DOT leaves out an option
    /// nothing starts and that starts nothing, and always draws ∅ (issue 34:
    /// mutants of the grouping and of the filter survived the tests above).
    #[test]
    fn labels_group_observations_and_unreached_options_are_left_out() {
        let act = |x: &str, a: &str, p, end| (x.to_string(), a.to_string(), p, end);
        let node = Node {
            name: "a".into(),
            acts: vec![
                act("x", "left", 1.0, 0.0),
                act("y", "right", 0.5, 1.0),
                act("z", "left", 1.0, 0.0),
                act("u", "left", 1.0, 0.0),
                act("v", "left", 1.0, 0.0),
            ],
        };
        assert_eq!(node.act_lines(), ["left 1.00, ends 0.00 in: x, z, u", "    v", "right 0.50, ends 1.00 in: y"]);
        let mut b = behaviour();
        b.options.push("c".into());
        let g = OptionGraph::new("t".into(), &b, None, 0.0);
        assert_eq!(g.nodes.len(), 4);
        let dot = g.dot();
        assert!(dot.contains("  n0 [label=\"∅\", shape=circle];\n"), "{dot}");
        assert!(dot.contains("  n1 [label=\"a\\n") && dot.contains("  n2 [label=\"b\\n"), "{dot}");
        assert!(!dot.contains("n3"), "c is neither started nor ends: {dot}");
        // An option only started (no edge leaves it) is drawn; ∅ too when
        // every edge from it fell under the threshold.
        let only = OptionGraph { edges: vec![Edge { from: 1, to: 2, when: vec![("y".into(), 1.0)] }], ..g.clone() };
        let dot = only.dot();
        assert!(dot.contains("  n0 [label=\"∅\", shape=circle];"), "{dot}");
        assert!(dot.contains("  n1 [label=") && dot.contains("  n2 [label=") && !dot.contains("n3"), "{dot}");
    }

    /// The layout reads the DOT, self-loops and reversed edges included,
    /// and both pictures are written.
    #[cfg(feature = "plots")]
    #[test]
    fn the_graph_is_drawn_as_svg_and_png() {
        let g = OptionGraph::new("t".into(), &behaviour(), None, 0.0);
        let dir = tempfile::tempdir().unwrap();
        let svg = dir.path().join("g.svg");
        let png = dir.path().join("g.png");
        super::super::draw::draw(&g, &svg, false).unwrap();
        super::super::draw::draw(&g, &png, true).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("left 0.75"), "{text}");
        assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    }
}

//! Explicit finite POMDPs ⟨S, A, Ω, T, O, R, γ, b₀⟩, read from the `.pomdp`
//! file format of Cassandra (pomdp.org), and run as an [`Environment`].
//!
//! The reader accepts the whole format: `discount`, `values: reward|cost`,
//! `states`/`actions`/`observations` as a count or a list of names, `start:`
//! as a distribution, `uniform`, a state, or `include:`/`exclude:` lists, and
//! `T:`/`O:`/`R:` entries as single entries, rows, whole matrices, `identity`
//! or `uniform`, with `*` wildcards; `#` starts a comment. Later entries
//! overwrite earlier ones. Errors name the line and what was expected.
//!
//! **As an environment.** The state starts from b₀; the first observation is
//! drawn from `O(· | s₀, a₀)` with a₀ the first action (the format has no
//! separate initial observation; for the many files whose observations do not
//! depend on the action this is the start state's own observation). Each
//! step samples `s' ~ T(s, a, ·)`, `x' ~ O(a, s', ·)`, and pays `R(a, s, s', x')`.
//! Episodes never terminate; they are truncated after `max_steps` steps.

use crate::env::{EnvError, Environment, Observation, Step};
use crate::Rng;
use rand::Rng as _;
use std::fmt;

/// An explicit finite POMDP.
#[derive(Clone, Debug, PartialEq)]
pub struct Pomdp {
    /// State names.
    pub states: Vec<String>,
    /// Action names.
    pub actions: Vec<String>,
    /// Observation names.
    pub observations: Vec<String>,
    /// γ.
    pub discount: f64,
    /// `t[a][s][s']`.
    pub t: Vec<Vec<Vec<f64>>>,
    /// `o[a][s'][x]`.
    pub o: Vec<Vec<Vec<f64>>>,
    /// `r[a][s][s'][x]` (rewards; costs are negated when read).
    pub r: Vec<Vec<Vec<Vec<f64>>>>,
    /// b₀.
    pub start: Vec<f64>,
}

/// A problem in a `.pomdp` file: the line, and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct PomdpError {
    /// 1-based line (0 when the problem is the file as a whole).
    pub line: usize,
    /// What was expected and what was found.
    pub message: String,
}

impl fmt::Display for PomdpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}", self.message)
        } else {
            write!(f, "line {}: {}", self.line, self.message)
        }
    }
}

impl std::error::Error for PomdpError {}

#[derive(Clone, Debug)]
struct Token<'a> {
    text: &'a str,
    line: usize,
}

fn tokenize(text: &str) -> Vec<Token<'_>> {
    let mut tokens = vec![];
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let content = line.split('#').next().unwrap_or("");
        for word in content.split_whitespace() {
            // A colon is a token of its own, even when glued to a word.
            let mut rest = word;
            while let Some(p) = rest.find(':') {
                if p > 0 {
                    tokens.push(Token { text: &rest[..p], line: line_no });
                }
                tokens.push(Token { text: ":", line: line_no });
                rest = &rest[p + 1..];
            }
            if !rest.is_empty() {
                tokens.push(Token { text: rest, line: line_no });
            }
        }
    }
    tokens
}

struct Parser<'a> {
    tokens: Vec<Token<'a>>,
    at: usize,
    last_line: usize,
}

/// The largest |A|·|S|²·|Ω| the reader accepts (dense tables, 8 bytes each).
pub const MAX_ENTRIES: u128 = 1 << 25;

const KEYWORDS: [&str; 10] = ["discount", "values", "states", "actions", "observations", "start", "T", "O", "R", "E"];

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<&Token<'a>> {
        self.tokens.get(self.at)
    }
    fn line(&self) -> usize {
        self.peek().map_or(self.last_line, |t| t.line)
    }
    fn err<T>(&self, message: String) -> Result<T, PomdpError> {
        Err(PomdpError { line: self.line(), message })
    }
    fn next(&mut self, what: &str) -> Result<Token<'a>, PomdpError> {
        match self.tokens.get(self.at) {
            Some(t) => {
                self.at += 1;
                self.last_line = t.line;
                Ok(t.clone())
            }
            None => self.err(format!("expected {what}, found the end of the file")),
        }
    }
    fn colon(&mut self) -> Result<(), PomdpError> {
        let t = self.next("`:`")?;
        if t.text != ":" {
            return Err(PomdpError { line: t.line, message: format!("expected `:`, found `{}`", t.text) });
        }
        Ok(())
    }
    fn at_colon(&self) -> bool {
        self.peek().is_some_and(|t| t.text == ":")
    }
    fn number(&mut self, what: &str) -> Result<f64, PomdpError> {
        let t = self.next(what)?;
        match t.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(PomdpError { line: t.line, message: format!("expected {what}, found `{}`", t.text) }),
        }
    }
    fn numbers(&mut self, n: usize, what: &str) -> Result<Vec<f64>, PomdpError> {
        (0..n).map(|_| self.number(what)).collect()
    }
    fn is_number(&self) -> bool {
        self.peek().is_some_and(|t| t.text.parse::<f64>().is_ok())
    }
    /// A count or a list of names, until the next keyword.
    fn names(&mut self, what: &str) -> Result<Vec<String>, PomdpError> {
        let first = self.next(what)?;
        if let Ok(n) = first.text.parse::<usize>() {
            if n > 1 << 20 {
                return Err(PomdpError {
                    line: first.line,
                    message: format!("{n} {what}s are more than this reader supports"),
                });
            }
            if n == 0 {
                return Err(PomdpError { line: first.line, message: format!("{what} must number at least 1") });
            }
            return Ok((0..n).map(|i| i.to_string()).collect());
        }
        let mut names = vec![first.text.to_string()];
        while let Some(t) = self.peek() {
            if KEYWORDS.contains(&t.text) || t.text == ":" {
                break;
            }
            names.push(t.text.to_string());
            self.at += 1;
        }
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return self.err(format!("{what}: `{n}` is named twice"));
            }
        }
        Ok(names)
    }
}

/// Which indices a name, an index or `*` stands for.
/// The two indices after the action of a `T` or `O` entry: (names, kind,
/// what the error says is expected) for rows and columns.
struct TableIndex<'a> {
    rows: (&'a [String], &'a str, &'a str),
    columns: (&'a [String], &'a str, &'a str),
    value: &'a str,
    /// `identity` is allowed for a whole matrix (square tables: `T`).
    identity: bool,
}

/// `T: a [: s [: s′ p]]` and `O: a [: s′ [: x p]]` share one grammar: after
/// the action, a whole matrix (or `uniform`, or `identity` for `T`), a row
/// (or `uniform`) for one row index, or one entry for both indices; every
/// index may be `*` or a list.
fn parse_table(
    p: &mut Parser,
    actions: &[String],
    index: TableIndex,
    table: &mut [Vec<Vec<f64>>],
) -> Result<(), PomdpError> {
    let (rows, row_kind, row_what) = index.rows;
    let (columns, column_kind, column_what) = index.columns;
    let (nr, nc) = (rows.len(), columns.len());
    let a = resolve(&p.next("an action")?, actions, "action")?;
    if !p.at_colon() {
        let m: Vec<Vec<f64>> = match p.peek().map(|t| t.text) {
            Some("identity") if index.identity => {
                p.next("identity")?;
                (0..nr).map(|i| (0..nc).map(|j| (i == j) as u8 as f64).collect()).collect()
            }
            Some("uniform") => {
                p.next("uniform")?;
                vec![vec![1.0 / nc as f64; nc]; nr]
            }
            _ => (0..nr).map(|_| p.numbers(nc, index.value)).collect::<Result<_, _>>()?,
        };
        for &ai in &a {
            table[ai] = m.clone();
        }
        return Ok(());
    }
    p.colon()?;
    let r = resolve(&p.next(row_what)?, rows, row_kind)?;
    if !p.at_colon() {
        let row = match p.peek().map(|t| t.text) {
            Some("uniform") => {
                p.next("uniform")?;
                vec![1.0 / nc as f64; nc]
            }
            _ => p.numbers(nc, index.value)?,
        };
        for &ai in &a {
            for &ri in &r {
                table[ai][ri] = row.clone();
            }
        }
        return Ok(());
    }
    p.colon()?;
    let c = resolve(&p.next(column_what)?, columns, column_kind)?;
    let v = p.number(index.value)?;
    for &ai in &a {
        for &ri in &r {
            for &ci in &c {
                table[ai][ri][ci] = v;
            }
        }
    }
    Ok(())
}

fn resolve(token: &Token, names: &[String], what: &str) -> Result<Vec<usize>, PomdpError> {
    if token.text == "*" {
        return Ok((0..names.len()).collect());
    }
    if let Some(i) = names.iter().position(|n| n == token.text) {
        return Ok(vec![i]);
    }
    if let Ok(i) = token.text.parse::<usize>() {
        if i < names.len() {
            return Ok(vec![i]);
        }
    }
    let shown: Vec<&str> = names.iter().take(8).map(|s| s.as_str()).collect();
    Err(PomdpError {
        line: token.line,
        message: format!(
            "expected {what} (a name, an index below {}, or `*`), found `{}`; {what}s: {}{}",
            names.len(),
            token.text,
            shown.join(", "),
            if names.len() > 8 { ", …" } else { "" }
        ),
    })
}

impl Pomdp {
    /// Reads a `.pomdp` file's text.
    pub fn parse(text: &str) -> Result<Pomdp, PomdpError> {
        let mut p = Parser { tokens: tokenize(text), at: 0, last_line: 1 };
        let mut discount = None;
        let mut cost = false;
        let mut states = None;
        let mut actions = None;
        let mut observations = None;
        // The preamble: any order, before the first T/O/R/start.
        while let Some(t) = p.peek() {
            let key = t.text;
            match key {
                "discount" | "values" | "states" | "actions" | "observations" => {
                    p.next("a keyword")?;
                    p.colon()?;
                }
                _ => break,
            }
            match key {
                "discount" => {
                    let d = p.number("a discount")?;
                    if !(0.0..=1.0).contains(&d) {
                        return Err(PomdpError {
                            line: p.last_line,
                            message: format!("discount must be in [0, 1], found {d}"),
                        });
                    }
                    discount = Some(d);
                }
                "values" => {
                    let v = p.next("`reward` or `cost`")?;
                    cost = match v.text {
                        "reward" => false,
                        "cost" => true,
                        other => {
                            return Err(PomdpError {
                                line: v.line,
                                message: format!("expected `reward` or `cost`, found `{other}`"),
                            })
                        }
                    };
                }
                "states" => states = Some(p.names("state")?),
                "actions" => actions = Some(p.names("action")?),
                _ => observations = Some(p.names("observation")?),
            }
        }
        let missing = |what: &str| PomdpError { line: 0, message: format!("the preamble has no `{what}:` line") };
        let states = states.ok_or_else(|| missing("states"))?;
        let actions = actions.ok_or_else(|| missing("actions"))?;
        let observations = observations.ok_or_else(|| missing("observations"))?;
        let discount = discount.ok_or_else(|| missing("discount"))?;
        let (ns, na, no) = (states.len(), actions.len(), observations.len());
        // R is stored dense over (a, s, s', x): refuse what would not fit.
        let entries = (na as u128) * (ns as u128) * (ns as u128) * (no as u128);
        if entries > MAX_ENTRIES {
            return Err(PomdpError {
                line: 0,
                message: format!(
                    "{ns} states, {na} actions and {no} observations make {entries} reward entries; \
                     at most {MAX_ENTRIES} are supported"
                ),
            });
        }
        let mut m = Pomdp {
            t: vec![vec![vec![0.0; ns]; ns]; na],
            o: vec![vec![vec![0.0; no]; ns]; na],
            r: vec![vec![vec![vec![0.0; no]; ns]; ns]; na],
            start: vec![1.0 / ns as f64; ns],
            states,
            actions,
            observations,
            discount,
        };
        while let Some(t) = p.peek() {
            let t = t.clone();
            match t.text {
                "start" => {
                    p.next("start")?;
                    m.parse_start(&mut p)?;
                }
                "T" => {
                    p.next("T")?;
                    p.colon()?;
                    m.parse_t(&mut p)?;
                }
                "O" => {
                    p.next("O")?;
                    p.colon()?;
                    m.parse_o(&mut p)?;
                }
                "R" => {
                    p.next("R")?;
                    p.colon()?;
                    m.parse_r(&mut p, cost)?;
                }
                other => {
                    return Err(PomdpError {
                        line: t.line,
                        message: format!("expected `T:`, `O:`, `R:` or `start:`, found `{other}`"),
                    })
                }
            }
        }
        m.check()?;
        Ok(m)
    }

    fn parse_start(&mut self, p: &mut Parser) -> Result<(), PomdpError> {
        let ns = self.states.len();
        let word = p.peek().map(|t| t.text.to_string());
        match word.as_deref() {
            Some("include") | Some("exclude") => {
                let include = word.as_deref() == Some("include");
                p.next("include")?;
                p.colon()?;
                let mut chosen = vec![!include; ns];
                let mut any = false;
                while let Some(t) = p.peek() {
                    if KEYWORDS.contains(&t.text) {
                        break;
                    }
                    let t = p.next("a state")?;
                    for s in resolve(&t, &self.states, "state")? {
                        chosen[s] = include;
                    }
                    any = true;
                }
                if !any {
                    return p.err("expected at least one state after `start include:`/`exclude:`".into());
                }
                let n = chosen.iter().filter(|&&c| c).count();
                if n == 0 {
                    return p.err("`start exclude:` excludes every state".into());
                }
                self.start = chosen.iter().map(|&c| if c { 1.0 / n as f64 } else { 0.0 }).collect();
            }
            _ => {
                p.colon()?;
                if p.peek().is_some_and(|t| t.text == "uniform") {
                    p.next("uniform")?;
                    self.start = vec![1.0 / ns as f64; ns];
                } else if p.is_number() && !lone_index(p, ns) {
                    self.start = p.numbers(ns, "a start probability")?;
                } else {
                    let t = p.next("a start distribution or state")?;
                    let s = resolve(&t, &self.states, "state")?;
                    self.start = vec![0.0; ns];
                    for i in &s {
                        self.start[*i] = 1.0 / s.len() as f64;
                    }
                }
            }
        }
        Ok(())
    }

    fn parse_t(&mut self, p: &mut Parser) -> Result<(), PomdpError> {
        let index = TableIndex {
            rows: (&self.states, "state", "a start state"),
            columns: (&self.states, "state", "an end state"),
            value: "a transition probability",
            identity: true,
        };
        parse_table(p, &self.actions, index, &mut self.t)
    }

    fn parse_o(&mut self, p: &mut Parser) -> Result<(), PomdpError> {
        let index = TableIndex {
            rows: (&self.states, "state", "an end state"),
            columns: (&self.observations, "observation", "an observation"),
            value: "an observation probability",
            identity: false,
        };
        parse_table(p, &self.actions, index, &mut self.o)
    }

    fn parse_r(&mut self, p: &mut Parser, cost: bool) -> Result<(), PomdpError> {
        let (ns, no) = (self.states.len(), self.observations.len());
        let sign = if cost { -1.0 } else { 1.0 };
        let a = resolve(&p.next("an action")?, &self.actions, "action")?;
        p.colon()?;
        let s = resolve(&p.next("a start state")?, &self.states, "state")?;
        if !p.at_colon() {
            // R: a : s  followed by an |S| × |O| matrix.
            let m: Vec<Vec<f64>> = (0..ns).map(|_| p.numbers(no, "a reward")).collect::<Result<_, _>>()?;
            for &ai in &a {
                for &si in &s {
                    for (ei, row) in m.iter().enumerate() {
                        self.r[ai][si][ei] = row.iter().map(|v| sign * v).collect();
                    }
                }
            }
            return Ok(());
        }
        p.colon()?;
        let e = resolve(&p.next("an end state")?, &self.states, "state")?;
        if !p.at_colon() {
            let row = p.numbers(no, "a reward")?;
            for &ai in &a {
                for &si in &s {
                    for &ei in &e {
                        self.r[ai][si][ei] = row.iter().map(|v| sign * v).collect();
                    }
                }
            }
            return Ok(());
        }
        p.colon()?;
        let x = resolve(&p.next("an observation")?, &self.observations, "observation")?;
        let v = p.number("a reward")?;
        for &ai in &a {
            for &si in &s {
                for &ei in &e {
                    for &xi in &x {
                        self.r[ai][si][ei][xi] = sign * v;
                    }
                }
            }
        }
        Ok(())
    }

    /// Checks that every row of T, O and b₀ is a probability distribution.
    fn check(&self) -> Result<(), PomdpError> {
        let bad = |message: String| Err(PomdpError { line: 0, message });
        let is_distribution =
            |row: &[f64]| row.iter().all(|&p| p >= 0.0) && (row.iter().sum::<f64>() - 1.0).abs() < 1e-6;
        if !is_distribution(&self.start) {
            return bad(format!("start: the distribution sums to {}, not 1", self.start.iter().sum::<f64>()));
        }
        for (a, rows) in self.t.iter().enumerate() {
            for (s, row) in rows.iter().enumerate() {
                if !is_distribution(row) {
                    return bad(format!(
                        "T: action `{}`, state `{}`: the probabilities sum to {}, not 1 (is an entry missing?)",
                        self.actions[a],
                        self.states[s],
                        row.iter().sum::<f64>()
                    ));
                }
            }
        }
        for (a, rows) in self.o.iter().enumerate() {
            for (s, row) in rows.iter().enumerate() {
                if !is_distribution(row) {
                    return bad(format!(
                        "O: action `{}`, end state `{}`: the probabilities sum to {}, not 1 (is an entry missing?)",
                        self.actions[a],
                        self.states[s],
                        row.iter().sum::<f64>()
                    ));
                }
            }
        }
        Ok(())
    }

    /// The non-zero `(s', x', T(s, a, s') · O(a, s', x'))` after `a` in `s`.
    pub fn outcomes(&self, s: usize, a: usize) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.t[a][s].iter().enumerate().filter(|(_, &pt)| pt > 0.0).flat_map(move |(s2, &pt)| {
            self.o[a][s2].iter().enumerate().filter(|(_, &po)| po > 0.0).map(move |(x, &po)| (s2, x, pt * po))
        })
    }

    /// Expected immediate reward `R(s, a) = Σ_{s'} T Σ_x O R`.
    pub fn expected_reward(&self, s: usize, a: usize) -> f64 {
        self.outcomes(s, a).map(|(s2, x, p)| p * self.r[a][s][s2][x]).sum()
    }
}

/// `start: 3` names a state when there are several: a lone integer followed
/// by a keyword or the end of the file.
fn lone_index(p: &Parser, ns: usize) -> bool {
    let integer = p.peek().is_some_and(|t| t.text.parse::<usize>().is_ok());
    let then_keyword = p.tokens.get(p.at + 1).is_none_or(|t| KEYWORDS.contains(&t.text));
    ns > 1 && integer && then_keyword
}

/// Samples an index with probability proportional to `weights`.
pub fn sample_index(weights: &[f64], rng: &mut Rng) -> usize {
    let u: f64 = rng.random::<f64>() * weights.iter().sum::<f64>();
    let mut acc = 0.0;
    let mut last = 0;
    for (i, &w) in weights.iter().enumerate() {
        if w > 0.0 {
            acc += w;
            last = i;
            if u < acc {
                return i;
            }
        }
    }
    last
}

/// A [`Pomdp`] as an environment.
#[derive(Clone, Debug)]
pub struct PomdpEnv {
    model: std::sync::Arc<Pomdp>,
    max_steps: usize,
    state: usize,
    t: usize,
}

impl PomdpEnv {
    /// Runs `model`, truncating episodes after `max_steps` steps.
    pub fn new(model: std::sync::Arc<Pomdp>, max_steps: usize) -> PomdpEnv {
        PomdpEnv { model, max_steps, state: 0, t: 0 }
    }
    /// The model.
    pub fn model(&self) -> &Pomdp {
        &self.model
    }
}

impl Environment for PomdpEnv {
    fn name(&self) -> &'static str {
        "pomdp"
    }
    fn n_features(&self) -> usize {
        self.model.observations.len()
    }
    fn n_actions(&self) -> usize {
        self.model.actions.len()
    }
    fn n_observations(&self) -> Option<usize> {
        Some(self.model.observations.len())
    }
    fn observation_label(&self, index: usize) -> String {
        self.model.observations.get(index).cloned().unwrap_or_else(|| "?".into())
    }
    fn action_label(&self, action: usize) -> String {
        self.model.actions.get(action).cloned().unwrap_or_else(|| "?".into())
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.state = sample_index(&self.model.start, rng);
        self.t = 0;
        let x = sample_index(&self.model.o[0][self.state], rng);
        observation.set_one_hot(x);
    }
    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        let n = self.model.actions.len();
        if action >= n {
            return Err(EnvError::ActionOutOfRange { env: "pomdp", action, n_actions: n });
        }
        if self.t >= self.max_steps {
            return Err(EnvError::EpisodeOver { env: "pomdp" });
        }
        let m = &self.model;
        let next = sample_index(&m.t[action][self.state], rng);
        let x = sample_index(&m.o[action][next], rng);
        let reward = m.r[action][self.state][next][x] as f32;
        self.state = next;
        self.t += 1;
        observation.set_one_hot(x);
        Ok(Step { reward, terminated: false, truncated: self.t >= self.max_steps })
    }
}

/// The POMDP files shipped with the crate: (name, text).
pub const BUILT_IN: [(&str, &str); 3] = [
    ("tiger", include_str!("../pomdps/tiger.pomdp")),
    ("load-unload", include_str!("../pomdps/load-unload.pomdp")),
    ("abab", include_str!("../pomdps/abab.pomdp")),
];

/// A shipped POMDP by name, or a `.pomdp` file by path; errors name the file.
pub fn load(name_or_path: &str) -> Result<Pomdp, String> {
    if let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
        return Pomdp::parse(text).map_err(|e| format!("built-in {name_or_path}: {e}"));
    }
    let text = std::fs::read_to_string(name_or_path).map_err(|e| {
        let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
        format!("{name_or_path}: not a shipped POMDP ({}) and not a readable file: {e}", names.join(", "))
    })?;
    Pomdp::parse(&text).map_err(|e| format!("{name_or_path}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_files_parse() {
        for (name, text) in BUILT_IN {
            let m = Pomdp::parse(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(m.discount > 0.0 && m.discount < 1.0, "{name}");
        }
        let tiger = load("tiger").unwrap();
        assert_eq!(tiger.states, ["tiger-left", "tiger-right"]);
        assert_eq!(tiger.actions, ["listen", "open-left", "open-right"]);
        assert_eq!(tiger.o[0][0], [0.85, 0.15]);
        assert_eq!(tiger.t[1][0], [0.5, 0.5]);
        assert_eq!(tiger.expected_reward(0, 0), -1.0);
        assert_eq!(tiger.expected_reward(0, 1), -100.0);
        assert_eq!(tiger.expected_reward(1, 1), 10.0);
    }

    /// Every form of the format, checked entry by entry.
    #[test]
    fn every_form_is_read() {
        let text = "
# A made-up model exercising the grammar.
discount: 0.9
values: cost
states: s0 s1 s2
actions: 2
observations: o0 o1
start include: s0 s2
T: * identity
T: 1 : s0 uniform
T: 1 : s1 0.2 0.3 0.5
T: 1 : s2 : s0 1.0
T: 1 : s2 : s2 0
O: * uniform
O: 0 : s1 : o0 1.0
O: 0 : s1 : o1 0.0
O: 1
1 0
0.5 0.5
0 1
R: * : * : * : * 1
R: 0 : s1 : s2 3 4
R: 1 : s2
1 2
3 4
5 6
";
        let m = Pomdp::parse(text).unwrap();
        assert_eq!(m.start, [0.5, 0.0, 0.5]);
        assert_eq!(m.t[0][1], [0.0, 1.0, 0.0]);
        assert!((m.t[1][0][2] - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(m.t[1][1], [0.2, 0.3, 0.5]);
        assert_eq!(m.t[1][2], [1.0, 0.0, 0.0]);
        assert_eq!(m.o[0][0], [0.5, 0.5]);
        assert_eq!(m.o[0][1], [1.0, 0.0]);
        assert_eq!(m.o[1][1], [0.5, 0.5]);
        assert_eq!(m.o[1][2], [0.0, 1.0]);
        // Costs are negated.
        assert_eq!(m.r[0][0][0][0], -1.0);
        assert_eq!(m.r[0][1][2], [-3.0, -4.0]);
        assert_eq!(m.r[1][2][1], [-3.0, -4.0]);
        let m = Pomdp::parse(
            "discount: 0.5\nstates: 2\nactions: a\nobservations: 1\nstart: 1\nT: a identity\nO: a uniform\n",
        )
        .unwrap();
        assert_eq!(m.start, [0.0, 1.0]);
        let m = Pomdp::parse(
            "discount: 0.5\nstates: 2\nactions: a\nobservations: 1\nT: a identity\nO: a uniform\nstart: 1",
        )
        .unwrap();
        assert_eq!(m.start, [0.0, 1.0]);
        let m = Pomdp::parse("discount: 0.5\nstates: 2\nactions: a\nobservations: 1\nstart: 0.25 0.75\nstart exclude: 0\nT: a identity\nO: a uniform\n").unwrap();
        assert_eq!(m.start, [0.0, 1.0]);
    }

    #[test]
    fn errors_name_the_line_and_what_was_expected() {
        let base = "discount: 0.9\nstates: 2\nactions: a b\nobservations: 2\n";
        let cases = [
            ("T: c : 0 : 1 1.0\n", 5, "expected action"),
            ("T: a : 0 : 1 x\n", 5, "expected a transition probability, found `x`"),
            ("T: a identity\nO: a uniform\nT: b\n1 0\n0\n", 9, "found the end of the file"),
            ("T: * identity\nO: a uniform\n", 0, "O: action `b`"),
            ("T: * identity\nT: a : 0 0.5 0.4\nO: * uniform\n", 0, "sum to 0.9"),
            ("Q: a\n", 5, "expected `T:`"),
            ("T: a : 5 uniform\n", 5, "an index below 2"),
            // `identity` is a transition matrix only.
            ("T: * identity\nO: * identity\n", 6, "expected an observation probability, found `identity`"),
            ("T: * identity\nO: a : 0 : 9 1.0\n", 6, "an index below 2"),
        ];
        for (body, line, expected) in cases {
            let e = Pomdp::parse(&format!("{base}{body}")).unwrap_err();
            assert_eq!(e.line, line, "{body:?}: {e}");
            assert!(e.to_string().contains(expected), "{body:?}: {e}");
        }
        assert!(Pomdp::parse("states: 2\n").unwrap_err().to_string().contains("no `actions:`"));
        assert!(Pomdp::parse("discount: 2\n").unwrap_err().to_string().contains("discount must be in [0, 1]"));
        // Found by the fuzzer: a huge count must be refused, not allocated.
        let huge = "discount: 0.5\nstates: 99999999999999\nactions: 2\nobservations: 2\n";
        assert!(Pomdp::parse(huge).unwrap_err().to_string().contains("more than this reader supports"));
        let big = "discount: 0.5\nstates: 100000\nactions: 2\nobservations: 2\n";
        assert!(Pomdp::parse(big).unwrap_err().to_string().contains("at most"));
    }
}

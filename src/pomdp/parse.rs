//! Reading the `.pomdp` format: a tokenizer, a parser with one function
//! per section (preamble, `start`, `T`/`O`, `R`), the checks that rows are
//! distributions, and the shipped files.

use super::model::{Pomdp, Rewards, SparseRows};
use std::collections::HashMap;
use std::fmt;
use std::ops::Range;

/// How far from 1 a row of T or O, or b₀, may sum: the classic files print
/// 6 decimals, and the worst row seen in 70 of them sums to 1.000008. Within
/// it a row is divided by its sum; beyond it the file is refused.
pub const SUM_TOLERANCE: f64 = 1e-5;

/// Rows within this of 1 are kept as written: their sum differs from 1 only
/// by f64 rounding of exact decimals (0.1 + 0.2 + 0.7), and dividing would
/// change results that earlier versions produced bit for bit.
pub const EXACT_SUM: f64 = 1e-9;

/// The most entries of T, O and R a file may set, wildcards expanded and
/// overwrites counted (8 to 16 bytes each once stored): `T: * : * : * 0.1`
/// on 1,000 states sets 10⁶ per action.
pub const MAX_ENTRIES: u64 = 1 << 25;

/// The most (action, state) pairs: each needs its own row of T and of O, so
/// the file implies at least that many entries.
pub const MAX_ROWS: u64 = 1 << 21;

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

/// Why [`load`] gave no model. The parse error is a field, not the
/// `source()`, because the message already contains it: a caller printing
/// the chain would show it twice.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// A shipped file does not parse (a bug of the crate).
    #[error("built-in {name}: {error}")]
    BuiltIn {
        /// The shipped name.
        name: String,
        /// Where and what.
        error: PomdpError,
    },
    /// Neither a shipped name nor a file that can be read.
    #[error("{path}: not a shipped POMDP ({shipped}) and not a readable file: {error}")]
    Unreadable {
        /// What was asked for.
        path: String,
        /// The shipped names, comma-separated.
        shipped: String,
        /// The file system's reason.
        error: std::io::Error,
    },
    /// The file was read and is not a valid `.pomdp` file.
    #[error("{path}: {error}")]
    Parse {
        /// The file.
        path: String,
        /// Where and what.
        error: PomdpError,
    },
}

impl LoadError {
    /// The file's line the error is about, if it is about one.
    pub fn line(&self) -> Option<usize> {
        match self {
            LoadError::BuiltIn { error, .. } | LoadError::Parse { error, .. } => Some(error.line).filter(|&l| l > 0),
            LoadError::Unreadable { .. } => None,
        }
    }
}

/// For callers whose errors are still strings (the experiment reader).
impl From<LoadError> for String {
    fn from(e: LoadError) -> String {
        e.to_string()
    }
}

/// The POMDP files shipped with the crate: (name, text).
pub const BUILT_IN: [(&str, &str); 3] = [
    ("tiger", include_str!("../../pomdps/tiger.pomdp")),
    ("load-unload", include_str!("../../pomdps/load-unload.pomdp")),
    ("abab", include_str!("../../pomdps/abab.pomdp")),
];

/// A shipped POMDP by name, or a `.pomdp` file by path; errors name the file
/// and keep the line.
pub fn load(name_or_path: &str) -> Result<Pomdp, LoadError> {
    if let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
        return Pomdp::parse(text).map_err(|error| LoadError::BuiltIn { name: name_or_path.into(), error });
    }
    let text = std::fs::read_to_string(name_or_path).map_err(|error| LoadError::Unreadable {
        path: name_or_path.into(),
        shipped: BUILT_IN.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
        error,
    })?;
    Pomdp::parse(&text).map_err(|error| LoadError::Parse { path: name_or_path.into(), error })
}

/// The declarations before the first entry.
struct Preamble {
    discount: f64,
    /// `values: cost`: every reward is negated.
    cost: bool,
    states: Vec<String>,
    actions: Vec<String>,
    observations: Vec<String>,
}

/// What the entries set, as they are read.
struct Entries {
    t: Table,
    o: Table,
    r: Rewards,
    /// b₀ and the line of its `start:` (0 without one: uniform).
    start: (Vec<f64>, usize),
}

impl Pomdp {
    /// Reads a `.pomdp` file's text: the preamble, then the entries of T, O,
    /// R and b₀, then the check that every row is a distribution.
    pub fn parse(text: &str) -> Result<Pomdp, PomdpError> {
        let mut p = Parser { tokens: tokenize(text), at: 0, last_line: 1, entries: 0 };
        let pre = parse_preamble(&mut p)?;
        let (ns, na) = (pre.states.len(), pre.actions.len());
        let names = (
            Names::new(&pre.actions, "action"),
            Names::new(&pre.states, "state"),
            Names::new(&pre.observations, "observation"),
        );
        let mut entries = Entries {
            t: Table::new(na * ns),
            o: Table::new(na * ns),
            r: Rewards::new(na, ns),
            start: (vec![1.0 / ns as f64; ns], 0),
        };
        parse_entries(&mut p, &names, if pre.cost { -1.0 } else { 1.0 }, &mut entries)?;
        drop(names);
        let Entries { t, o, r, start: (start, start_line) } = entries;
        let start = check_start(start, start_line)?;
        let Preamble { discount, states, actions, observations, .. } = pre;
        let t = t.finish(&|i| format!("T: action `{}`, state `{}`", actions[i / ns], states[i % ns]))?;
        let o = o.finish(&|i| format!("O: action `{}`, end state `{}`", actions[i / ns], states[i % ns]))?;
        Ok(Pomdp { states, actions, observations, discount, start, t, o, r })
    }
}

/// The preamble: `discount`, `values`, `states`, `actions` and
/// `observations`, in any order, before the first `T`/`O`/`R`/`start`; each
/// but `values` is required, and |A|·|S| is held to [`MAX_ROWS`].
fn parse_preamble(p: &mut Parser) -> Result<Preamble, PomdpError> {
    let (mut discount, mut cost, mut states, mut actions, mut observations) = (None, false, None, None, None);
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
            "discount" => discount = Some(parse_discount(p)?),
            "values" => cost = parse_values(p)?,
            "states" => states = Some(p.names("state")?),
            "actions" => actions = Some(p.names("action")?),
            _ => observations = Some(p.names("observation")?),
        }
    }
    let missing = |what: &str| PomdpError { line: 0, message: format!("the preamble has no `{what}:` line") };
    // In this order: the first missing line is the one named.
    let states = states.ok_or_else(|| missing("states"))?;
    let actions = actions.ok_or_else(|| missing("actions"))?;
    let observations = observations.ok_or_else(|| missing("observations"))?;
    let discount = discount.ok_or_else(|| missing("discount"))?;
    let (ns, na) = (states.len(), actions.len());
    let pairs = (na as u64) * (ns as u64);
    if pairs > MAX_ROWS {
        return Err(PomdpError {
            line: 0,
            message: format!(
                "{na} actions and {ns} states make {pairs} (action, state) pairs, each of which needs \
                 its own rows of T and O, so at least as many entries; at most {MAX_ROWS} are supported"
            ),
        });
    }
    Ok(Preamble { discount, cost, states, actions, observations })
}

/// `discount: γ`, with γ in [0, 1].
fn parse_discount(p: &mut Parser) -> Result<f64, PomdpError> {
    let d = p.number("a discount")?;
    if !(0.0..=1.0).contains(&d) {
        return Err(PomdpError { line: p.last_line, message: format!("discount must be in [0, 1], found {d}") });
    }
    Ok(d)
}

/// `values: reward|cost`: whether the values are costs.
fn parse_values(p: &mut Parser) -> Result<bool, PomdpError> {
    let v = p.next("`reward` or `cost`")?;
    // The plurals are not on the format's page but are in classic files.
    match v.text {
        "reward" | "rewards" => Ok(false),
        "cost" | "costs" => Ok(true),
        other => Err(PomdpError { line: v.line, message: format!("expected `reward` or `cost`, found `{other}`") }),
    }
}

/// The entries after the preamble, `start`, `T`, `O` and `R`, in any order
/// (later ones overwrite earlier ones), until the end of the file.
fn parse_entries(p: &mut Parser, names: &(Names, Names, Names), sign: f64, e: &mut Entries) -> Result<(), PomdpError> {
    while let Some(tok) = p.peek() {
        let tok = tok.clone();
        match tok.text {
            "start" => {
                p.next("start")?;
                e.start = (parse_start(p, &names.1)?, tok.line);
            }
            "T" => {
                p.next("T")?;
                p.colon()?;
                let index = TableIndex {
                    rows: (&names.1, "a start state"),
                    columns: (&names.1, "an end state"),
                    value: "a transition probability",
                    identity: true,
                };
                parse_table(p, &names.0, index, &mut e.t)?;
            }
            "O" => {
                p.next("O")?;
                p.colon()?;
                let index = TableIndex {
                    rows: (&names.1, "an end state"),
                    columns: (&names.2, "an observation"),
                    value: "an observation probability",
                    identity: false,
                };
                parse_table(p, &names.0, index, &mut e.o)?;
            }
            "R" => {
                p.next("R")?;
                p.colon()?;
                parse_r(p, (&names.0, &names.1, &names.2), sign, &mut e.r)?;
            }
            other => {
                return Err(PomdpError {
                    line: tok.line,
                    message: format!("expected `T:`, `O:`, `R:` or `start:`, found `{other}`"),
                })
            }
        }
    }
    Ok(())
}

/// b₀ as read (from the `start:` on `line`), checked and renormalised as a
/// row of T or O is.
fn check_start(mut start: Vec<f64>, line: usize) -> Result<Vec<f64>, PomdpError> {
    let sum: f64 = start.iter().sum();
    match renormalise(sum) {
        Some(1.0) => {}
        Some(s) => start.iter_mut().for_each(|p| *p /= s),
        None => {
            return Err(PomdpError {
                line,
                message: format!("start: the distribution sums to {sum}, not 1 (within {SUM_TOLERANCE:e})"),
            })
        }
    }
    Ok(start)
}

/// Rows of T or O while the file is read: sorted (column, value) pairs, and
/// the last line that wrote each row, for the distribution check's message.
struct Table {
    rows: Vec<Vec<(u32, f64)>>,
    lines: Vec<usize>,
}

impl Table {
    fn new(n_rows: usize) -> Table {
        Table { rows: vec![vec![]; n_rows], lines: vec![0; n_rows] }
    }
    fn set(&mut self, i: usize, j: usize, v: f64, line: usize) {
        let row = &mut self.rows[i];
        match row.binary_search_by_key(&(j as u32), |e| e.0) {
            Ok(k) => row[k].1 = v,
            Err(k) => row.insert(k, (j as u32, v)),
        }
        self.lines[i] = line;
    }
    fn set_row(&mut self, i: usize, dense: &[f64], line: usize) {
        let row = &mut self.rows[i];
        row.clear();
        row.extend(dense.iter().enumerate().filter(|e| *e.1 != 0.0).map(|(j, &v)| (j as u32, v)));
        self.lines[i] = line;
    }

    /// Checks every row against [`SUM_TOLERANCE`], renormalises those
    /// beyond [`EXACT_SUM`], and compresses. `what(i)` names row i.
    fn finish(mut self, what: &dyn Fn(usize) -> String) -> Result<SparseRows, PomdpError> {
        for (i, row) in self.rows.iter_mut().enumerate() {
            // `+ 0.0`: an empty row sums to −0, which would print as such.
            let sum: f64 = row.iter().map(|e| e.1).sum::<f64>() + 0.0;
            match renormalise(sum) {
                Some(1.0) => {}
                Some(s) => row.iter_mut().for_each(|e| e.1 /= s),
                None => {
                    let hint = if self.lines[i] == 0 { "no entry gives this row" } else { "is an entry missing?" };
                    return Err(PomdpError {
                        line: self.lines[i],
                        message: format!(
                            "{}: the probabilities sum to {sum}, not 1 (within {SUM_TOLERANCE:e}; {hint})",
                            what(i)
                        ),
                    });
                }
            }
        }
        Ok(SparseRows::from_rows(&self.rows))
    }
}

/// What to divide a row summing to `sum` by: 1 (keep it) within
/// [`EXACT_SUM`], the sum itself within [`SUM_TOLERANCE`], else `None`.
fn renormalise(sum: f64) -> Option<f64> {
    let off = (sum - 1.0).abs();
    if off <= EXACT_SUM {
        Some(1.0)
    } else if off <= SUM_TOLERANCE {
        Some(sum)
    } else {
        None
    }
}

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
    /// Entries of T, O and R set so far, wildcards expanded.
    entries: u64,
}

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
    /// The colon some files put before an entry's value
    /// (`T: a : s : s' : 0.5`): skipped.
    fn optional_colon(&mut self) {
        if self.at_colon() {
            self.at += 1;
        }
    }
    fn number(&mut self, what: &str) -> Result<f64, PomdpError> {
        let t = self.next(what)?;
        match t.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(PomdpError { line: t.line, message: format!("expected {what}, found `{}`", t.text) }),
        }
    }
    /// A number that must be a probability's: finite and ≥ 0 (sums are
    /// checked once the file is read).
    fn probability(&mut self, what: &str) -> Result<f64, PomdpError> {
        let v = self.number(what)?;
        if v < 0.0 {
            return Err(PomdpError { line: self.last_line, message: format!("{what} must be ≥ 0, found {v}") });
        }
        Ok(v)
    }
    fn numbers(&mut self, n: usize, what: &str) -> Result<Vec<f64>, PomdpError> {
        (0..n).map(|_| self.number(what)).collect()
    }
    fn probabilities(&mut self, n: usize, what: &str) -> Result<Vec<f64>, PomdpError> {
        (0..n).map(|_| self.probability(what)).collect()
    }
    fn is_number(&self) -> bool {
        self.peek().is_some_and(|t| t.text.parse::<f64>().is_ok())
    }
    /// Counts `n` entries about to be set, refusing past [`MAX_ENTRIES`]
    /// before anything is allocated.
    fn charge(&mut self, n: u64) -> Result<(), PomdpError> {
        self.entries = self.entries.saturating_add(n);
        if self.entries > MAX_ENTRIES {
            return self.err(format!(
                "with this entry the file sets {} entries of T, O and R (wildcards expanded, overwrites counted); \
                 at most {MAX_ENTRIES} are supported",
                self.entries
            ));
        }
        Ok(())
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
        if names.len() > 1 << 20 {
            return self.err(format!("{} {what}s are more than this reader supports", names.len()));
        }
        let mut seen = std::collections::HashSet::new();
        for n in &names {
            if !seen.insert(n.as_str()) {
                return self.err(format!("{what}: `{n}` is named twice"));
            }
        }
        Ok(names)
    }
}

/// States, actions or observations, looked up by name (a hash map: Tag's
/// 870 states would make a linear search the reader's main cost).
struct Names<'a> {
    list: &'a [String],
    by_name: HashMap<&'a str, usize>,
    kind: &'a str,
}

impl<'a> Names<'a> {
    fn new(list: &'a [String], kind: &'a str) -> Names<'a> {
        Names { list, by_name: list.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect(), kind }
    }
    fn len(&self) -> usize {
        self.list.len()
    }

    /// The indices a name, an index or `*` stands for.
    fn resolve(&self, token: &Token) -> Result<Range<usize>, PomdpError> {
        if token.text == "*" {
            return Ok(0..self.len());
        }
        if let Some(&i) = self.by_name.get(token.text) {
            return Ok(i..i + 1);
        }
        if let Ok(i) = token.text.parse::<usize>() {
            if i < self.len() {
                return Ok(i..i + 1);
            }
        }
        let shown: Vec<&str> = self.list.iter().take(8).map(|s| s.as_str()).collect();
        let what = self.kind;
        Err(PomdpError {
            line: token.line,
            message: format!(
                "expected {what} (a name, an index below {}, or `*`), found `{}`; {what}s: {}{}",
                self.len(),
                token.text,
                shown.join(", "),
                if self.len() > 8 { ", …" } else { "" }
            ),
        })
    }
}

fn count(r: &Range<usize>) -> u64 {
    r.len() as u64
}

/// The two indices after the action of a `T` or `O` entry, and what an
/// error says is expected for each and for the value.
struct TableIndex<'a> {
    rows: (&'a Names<'a>, &'a str),
    columns: (&'a Names<'a>, &'a str),
    value: &'a str,
    /// `identity` is allowed for a whole matrix (square tables: `T`).
    identity: bool,
}

/// `T: a [: s [: s′ [:] p]]` and `O: a [: s′ [: x [:] p]]` share one
/// grammar: after the action, a whole matrix (or `uniform`, or `identity`
/// for `T`), a row (or `uniform`) for one row index, or one entry for both
/// indices; every index may be `*`. Row `r` of action `a` is `a·rows + r`.
fn parse_table(p: &mut Parser, actions: &Names, index: TableIndex, table: &mut Table) -> Result<(), PomdpError> {
    let (rows, row_what) = index.rows;
    let (columns, column_what) = index.columns;
    let (nr, nc) = (rows.len(), columns.len());
    let a = actions.resolve(&p.next("an action")?)?;
    if !p.at_colon() {
        let line = p.line();
        match p.peek().map(|t| t.text) {
            Some("identity") if index.identity => {
                p.next("identity")?;
                p.charge(count(&a) * nr as u64)?;
                for ai in a {
                    for r in 0..nr {
                        table.set_row(ai * nr + r, &[], line);
                        table.set(ai * nr + r, r, 1.0, line);
                    }
                }
            }
            Some("uniform") => {
                p.next("uniform")?;
                p.charge(count(&a) * (nr * nc) as u64)?;
                let row = vec![1.0 / nc as f64; nc];
                for ai in a {
                    for r in 0..nr {
                        table.set_row(ai * nr + r, &row, line);
                    }
                }
            }
            _ => {
                // The numbers are in the file, so reading them first costs
                // memory in proportion to its size.
                let m = (0..nr).map(|_| p.probabilities(nc, index.value)).collect::<Result<Vec<_>, _>>()?;
                p.charge(count(&a) * (nr * nc) as u64)?;
                for ai in a {
                    for (r, row) in m.iter().enumerate() {
                        table.set_row(ai * nr + r, row, line);
                    }
                }
            }
        }
        return Ok(());
    }
    p.colon()?;
    let r = rows.resolve(&p.next(row_what)?)?;
    if !p.at_colon() {
        let line = p.line();
        let row = match p.peek().map(|t| t.text) {
            Some("uniform") => {
                p.next("uniform")?;
                p.charge(count(&a) * count(&r) * nc as u64)?;
                vec![1.0 / nc as f64; nc]
            }
            _ => {
                let row = p.probabilities(nc, index.value)?;
                p.charge(count(&a) * count(&r) * nc as u64)?;
                row
            }
        };
        for ai in a {
            for ri in r.clone() {
                table.set_row(ai * nr + ri, &row, line);
            }
        }
        return Ok(());
    }
    p.colon()?;
    let c = columns.resolve(&p.next(column_what)?)?;
    p.optional_colon();
    let v = p.probability(index.value)?;
    p.charge(count(&a) * count(&r) * count(&c))?;
    let line = p.last_line;
    for ai in a {
        for ri in r.clone() {
            for ci in c.clone() {
                table.set(ai * nr + ri, ci, v, line);
            }
        }
    }
    Ok(())
}

/// `R: a : s [: s′ [: x [:] v]]`: after the start state, an |S| × |Ω|
/// matrix, after the end state a row over observations, or one value.
fn parse_r(p: &mut Parser, names: (&Names, &Names, &Names), sign: f64, r: &mut Rewards) -> Result<(), PomdpError> {
    let (actions, states, observations) = names;
    let (ns, no) = (states.len(), observations.len());
    let a = actions.resolve(&p.next("an action")?)?;
    p.colon()?;
    let s = states.resolve(&p.next("a start state")?)?;
    if !p.at_colon() {
        let m: Vec<Vec<f64>> = (0..ns).map(|_| p.numbers(no, "a reward")).collect::<Result<_, _>>()?;
        p.charge(count(&a) * count(&s) * (ns * no) as u64)?;
        for ai in a {
            for si in s.clone() {
                for (ei, row) in m.iter().enumerate() {
                    let row: Vec<f64> = row.iter().map(|v| sign * v).collect();
                    r.set_end_row(ai * ns + si, ei, &row);
                }
            }
        }
        return Ok(());
    }
    p.colon()?;
    let e = states.resolve(&p.next("an end state")?)?;
    if !p.at_colon() {
        let row: Vec<f64> = p.numbers(no, "a reward")?.iter().map(|v| sign * v).collect();
        p.charge(count(&a) * count(&s) * count(&e) * no as u64)?;
        for ai in a {
            for si in s.clone() {
                for ei in e.clone() {
                    r.set_end_row(ai * ns + si, ei, &row);
                }
            }
        }
        return Ok(());
    }
    p.colon()?;
    let x = observations.resolve(&p.next("an observation")?)?;
    p.optional_colon();
    let v = sign * p.number("a reward")?;
    let (all_ends, all_observations) = (e.len() == ns, x.len() == no);
    // Wildcards store one number at the widest level they cover.
    let per_pair = match (all_ends, all_observations) {
        (true, true) => 1,
        (false, true) => count(&e),
        _ => count(&e) * count(&x),
    };
    p.charge(count(&a) * count(&s) * per_pair)?;
    for ai in a {
        for si in s.clone() {
            let i = ai * ns + si;
            match (all_ends, all_observations) {
                (true, true) => r.set_all(i, v),
                (false, true) => e.clone().for_each(|ei| r.set_end(i, ei, v)),
                _ => {
                    for ei in e.clone() {
                        for xi in x.clone() {
                            r.set_entry(i, ei, xi, v);
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

fn parse_start(p: &mut Parser, states: &Names) -> Result<Vec<f64>, PomdpError> {
    let ns = states.len();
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
                for s in states.resolve(&t)? {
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
            Ok(chosen.iter().map(|&c| if c { 1.0 / n as f64 } else { 0.0 }).collect())
        }
        _ => {
            p.colon()?;
            if p.peek().is_some_and(|t| t.text == "uniform") {
                p.next("uniform")?;
                Ok(vec![1.0 / ns as f64; ns])
            } else if p.is_number() && !lone_index(p, ns) {
                p.probabilities(ns, "a start probability")
            } else {
                let t = p.next("a start distribution or state")?;
                let s = states.resolve(&t)?;
                let mut start = vec![0.0; ns];
                let n = s.len();
                for i in s {
                    start[i] = 1.0 / n as f64;
                }
                Ok(start)
            }
        }
    }
}

/// `start: 3` names a state when there are several: a lone integer followed
/// by a keyword or the end of the file.
fn lone_index(p: &Parser, ns: usize) -> bool {
    let integer = p.peek().is_some_and(|t| t.text.parse::<usize>().is_ok());
    let then_keyword = p.tokens.get(p.at + 1).is_none_or(|t| KEYWORDS.contains(&t.text));
    ns > 1 && integer && then_keyword
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pomdp::sample_index;
    use crate::Rng;
    use rand::SeedableRng;

    /// Row `T(s, a, ·)` written out densely.
    fn t_row(m: &Pomdp, a: usize, s: usize) -> Vec<f64> {
        (0..m.states.len()).map(|s2| m.transition(s, a, s2)).collect()
    }

    /// Row `O(a, s′, ·)` written out densely.
    fn o_row(m: &Pomdp, a: usize, s2: usize) -> Vec<f64> {
        (0..m.observations.len()).map(|x| m.observation(a, s2, x)).collect()
    }

    /// `R(a, s, s′, ·)` written out densely.
    fn r_row(m: &Pomdp, a: usize, s: usize, s2: usize) -> Vec<f64> {
        (0..m.observations.len()).map(|x| m.reward(a, s, s2, x)).collect()
    }

    const BASE: &str = "discount: 0.9\nstates: 3\nactions: a b\nobservations: 2\n";

    #[test]
    fn shipped_files_parse() {
        for (name, text) in BUILT_IN {
            let m = Pomdp::parse(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(m.discount > 0.0 && m.discount < 1.0, "{name}");
        }
        let tiger = load("tiger").unwrap();
        assert_eq!(tiger.states, ["tiger-left", "tiger-right"]);
        assert_eq!(tiger.actions, ["listen", "open-left", "open-right"]);
        assert_eq!(o_row(&tiger, 0, 0), [0.85, 0.15]);
        assert_eq!(t_row(&tiger, 1, 0), [0.5, 0.5]);
        assert_eq!(tiger.expected_reward(0, 0), -1.0);
        assert_eq!(tiger.expected_reward(0, 1), -100.0);
        assert_eq!(tiger.expected_reward(1, 1), 10.0);
        // Tiger's R is given by (a, s): one number per pair, no overrides.
        assert_eq!(tiger.tables().2.n_entries(), 6);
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
        assert_eq!(t_row(&m, 0, 1), [0.0, 1.0, 0.0]);
        assert!((m.transition(0, 1, 2) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(t_row(&m, 1, 1), [0.2, 0.3, 0.5]);
        assert_eq!(t_row(&m, 1, 2), [1.0, 0.0, 0.0]);
        assert_eq!(o_row(&m, 0, 0), [0.5, 0.5]);
        assert_eq!(o_row(&m, 0, 1), [1.0, 0.0]);
        assert_eq!(o_row(&m, 1, 1), [0.5, 0.5]);
        assert_eq!(o_row(&m, 1, 2), [0.0, 1.0]);
        // Costs are negated.
        assert_eq!(m.reward(0, 0, 0, 0), -1.0);
        assert_eq!(r_row(&m, 0, 1, 2), [-3.0, -4.0]);
        assert_eq!(r_row(&m, 0, 1, 1), [-1.0, -1.0]);
        assert_eq!(r_row(&m, 1, 2, 0), [-1.0, -2.0]);
        assert_eq!(r_row(&m, 1, 2, 1), [-3.0, -4.0]);
        assert_eq!(r_row(&m, 1, 2, 2), [-5.0, -6.0]);
        assert_eq!(r_row(&m, 1, 1, 2), [-1.0, -1.0]);
        // Zeros are not stored: action 0 keeps its 3 identity entries,
        // action 1 has 3 (uniform) + 3 + 1 (s2 → s0; s2 → s2 was zeroed).
        assert_eq!(m.tables().0.n_entries(), 10);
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

    /// The full-matrix form of T (`T: a` then |S| rows) and the row form of
    /// O (`O: a : s'` then |Ω| values), entry by entry.
    #[test]
    fn full_t_matrix_and_o_rows_are_read() {
        let text = format!(
            "{BASE}T: a\n0.1 0.2 0.7\n0 1 0\n0.5 0 0.5\nT: b\n1 0 0\n1 0 0\n0.25 0.25 0.5\n\
             O: * : 0 0.3 0.7\nO: * : 1 1 0\nO: a : 2 0.6 0.4\nO: b : 2 0 1\n"
        );
        let m = Pomdp::parse(&text).unwrap();
        assert_eq!(t_row(&m, 0, 0), [0.1, 0.2, 0.7]);
        assert_eq!(t_row(&m, 0, 1), [0.0, 1.0, 0.0]);
        assert_eq!(t_row(&m, 0, 2), [0.5, 0.0, 0.5]);
        assert_eq!(t_row(&m, 1, 1), [1.0, 0.0, 0.0]);
        assert_eq!(t_row(&m, 1, 2), [0.25, 0.25, 0.5]);
        assert_eq!(o_row(&m, 0, 0), [0.3, 0.7]);
        assert_eq!(o_row(&m, 1, 0), [0.3, 0.7]);
        assert_eq!(o_row(&m, 1, 1), [1.0, 0.0]);
        assert_eq!(o_row(&m, 0, 2), [0.6, 0.4]);
        assert_eq!(o_row(&m, 1, 2), [0.0, 1.0]);
        // A short matrix is an error at the token that is not a number.
        let e = Pomdp::parse(&format!("{BASE}T: a\n0.1 0.2 0.7\n0 1 0\nO: * uniform\n")).unwrap_err();
        assert_eq!(e.line, 8);
        assert!(e.message.contains("expected a transition probability, found `O`"), "{e}");
    }

    /// Rows that sum to 1 within 1e-5 are divided by their sum; within
    /// 1e-9 they are kept bit for bit; beyond 1e-5 refused with the
    /// tolerance named, for T, O and start.
    #[test]
    fn rounding_is_tolerated_and_renormalised() {
        let text = format!(
            "{BASE}start: 0.333333 0.333333 0.333333\nT: a : 0 0.200002 0.300003 0.500003\n\
             T: a : 1 0.1 0.2 0.7\nT: a : 2 identity\nT: b identity\nO: * uniform\nO: b : 1 0.499999 0.5\n"
        );
        // `T: a : 2 identity` is not a row form; use a plain entry instead.
        let text = text.replace("T: a : 2 identity", "T: a : 2 : 2 1.0");
        let m = Pomdp::parse(&text).unwrap();
        let s: f64 = m.start.iter().sum();
        assert!((s - 1.0).abs() < 1e-15 && m.start[0] == m.start[2], "{:?}", m.start);
        let row = t_row(&m, 0, 0);
        let sum = 0.200002 + 0.300003 + 0.500003;
        assert_eq!(row, [0.200002 / sum, 0.300003 / sum, 0.500003 / sum]);
        // 0.1 + 0.2 + 0.7 is 0.9999999999999999 in f64: kept as written.
        assert_eq!(t_row(&m, 0, 1), [0.1, 0.2, 0.7]);
        let o = o_row(&m, 1, 1);
        let sum = 0.499999 + 0.5;
        assert_eq!(o, [0.499999 / sum, 0.5 / sum]);
        // Beyond the tolerance: today's message, the tolerance, the line.
        let bad = text.replace("0.500003", "0.50003");
        let e = Pomdp::parse(&bad).unwrap_err();
        assert_eq!(e.line, 6, "{e}");
        assert!(e.message.contains("T: action `a`, state `0`: the probabilities sum to 1.000035"), "{e}");
        assert!(e.message.contains("not 1 (within 1e-5; is an entry missing?)"), "{e}");
        let e = Pomdp::parse(&text.replace("0.499999", "0.49")).unwrap_err();
        assert_eq!(e.line, 11);
        assert!(e.message.contains("O: action `b`, end state `1`: the probabilities sum to 0.99"), "{e}");
        let e = Pomdp::parse(&text.replace("start: 0.333333", "start: 0.3333")).unwrap_err();
        assert_eq!(e.line, 5);
        assert!(e.message.contains("start: the distribution sums to 0.99996"), "{e}");
        assert!(e.message.contains("within 1e-5"), "{e}");
    }

    #[test]
    fn plural_values_and_colons_before_values_are_read() {
        let body = "T: a : 0 : 1 : 1.0\nT: a : 1 : 1 : 1.0\nT: a : 2 : 2 :1.0\nT: b identity\n\
                    O: * : * : 0 : 0.25\nO: * : * : 1: 0.75\nR: a : 0 : 1 : 1 : 5\nR: b : * : * : * :-2\n";
        let m =
            Pomdp::parse(&format!("{}{body}", BASE.replace("observations", "values: rewards\nobservations"))).unwrap();
        assert_eq!(t_row(&m, 0, 0), [0.0, 1.0, 0.0]);
        assert_eq!(t_row(&m, 0, 2), [0.0, 0.0, 1.0]);
        assert_eq!(o_row(&m, 1, 2), [0.25, 0.75]);
        assert_eq!(r_row(&m, 0, 0, 1), [0.0, 5.0]);
        assert_eq!(r_row(&m, 1, 2, 0), [-2.0, -2.0]);
        let m =
            Pomdp::parse(&format!("{}{body}", BASE.replace("observations", "values: costs\nobservations"))).unwrap();
        assert_eq!(r_row(&m, 0, 0, 1), [0.0, -5.0]);
        let e = Pomdp::parse(&BASE.replace("observations", "values: reword\nobservations")).unwrap_err();
        assert_eq!((e.line, e.message.as_str()), (4, "expected `reward` or `cost`, found `reword`"));
        // Two colons are still an error, at the second.
        let e = Pomdp::parse(&format!("{BASE}T: a : 0 : 1 : : 1.0\n")).unwrap_err();
        assert_eq!(e.line, 5);
        assert!(e.message.contains("expected a transition probability, found `:`"), "{e}");
    }

    /// R by (a, s), (a, s, s′) and (a, s, s′, x), and what a later, wider
    /// entry does to the narrower ones before it: overwrites them.
    #[test]
    fn reward_forms_and_their_overwrites() {
        let t = "T: * identity\nO: * uniform\n";
        let r = "R: a : 0 : * : * 1\nR: a : 0 : 2 : * 2\nR: a : 0 : 2 : 1 3\nR: a : 1 : * : 1 4\n\
                 R: b : * : * : * 5\nR: b : 1 : * : * 6\nR: b : 2 : 0 : 0 7\nR: b : 2 : * : * 8\n";
        let m = Pomdp::parse(&format!("{BASE}{t}{r}")).unwrap();
        assert_eq!(r_row(&m, 0, 0, 0), [1.0, 1.0]);
        assert_eq!(r_row(&m, 0, 0, 2), [2.0, 3.0]);
        for s2 in 0..3 {
            assert_eq!(r_row(&m, 0, 1, s2), [0.0, 4.0]);
            assert_eq!(r_row(&m, 0, 2, s2), [0.0, 0.0]);
            assert_eq!(r_row(&m, 1, 0, s2), [5.0, 5.0]);
            assert_eq!(r_row(&m, 1, 1, s2), [6.0, 6.0]);
            // The (a, s) entry on line 12 overwrote line 11's (a, s, s′, x).
            assert_eq!(r_row(&m, 1, 2, s2), [8.0, 8.0]);
        }
        // One number per (a, s) pair (6), an override for s′ = 2 with one
        // for x = 1 (2), three end states with one observation each (6).
        assert_eq!(m.tables().2.n_entries(), 14);
        // The row form over observations after a narrower entry.
        let m = Pomdp::parse(&format!("{BASE}{t}R: a : 0 : 1 : 0 9\nR: a : 0 : 1 3 4\n")).unwrap();
        assert_eq!(r_row(&m, 0, 0, 1), [3.0, 4.0]);
        assert_eq!(r_row(&m, 0, 0, 0), [0.0, 0.0]);
    }

    /// A sparse model far beyond the old dense limit loads in memory that
    /// follows its entries.
    #[test]
    fn large_sparse_models_load() {
        let text = "discount: 0.9\nstates: 3000\nactions: 3\nobservations: 3000\nstart: 0\n\
                    T: * : * : 0 1.0\nT: 1 : 5 : 6 1.0\nT: 1 : 5 : 0 0\nO: * : * : 7 1.0\n\
                    R: * : * : * : * -1\nR: 2 : 0 : 0 : 7 10\n";
        let m = Pomdp::parse(text).unwrap();
        assert_eq!(m.transition(5, 1, 6), 1.0);
        assert_eq!(m.transition(5, 1, 0), 0.0);
        assert_eq!(m.transition(4, 1, 0), 1.0);
        assert_eq!(m.observation(0, 2999, 7), 1.0);
        assert_eq!(m.reward(2, 0, 0, 7), 10.0);
        assert_eq!(m.reward(2, 0, 0, 6), -1.0);
        assert_eq!(m.reward(2, 1, 0, 7), -1.0);
        // 9,000 T and 9,000 O entries, 9,000 (a, s) rewards and 2 overrides,
        // where dense R would need 8.1·10¹⁰.
        assert_eq!(m.n_entries(), 9000 + 9000 + 9000 + 2);
    }

    /// Same seed, same episode; and the sparse sampler draws what the dense
    /// `sample_index` draws on the same rows.
    #[test]
    fn sampling_is_the_dense_samplers() {
        let m =
            Pomdp::parse(&format!("{BASE}T: a\n0.1 0 0.9\n0 0.5 0.5\n0.3 0.3 0.4\nT: b uniform\nO: * : * 0.6 0.4\n"))
                .unwrap();
        let (t, _, _) = m.tables();
        let mut r1 = Rng::seed_from_u64(7);
        let mut r2 = Rng::seed_from_u64(7);
        for k in 0..3000 {
            let (a, s) = (k % 2, k % 3);
            assert_eq!(t.sample(a * 3 + s, &mut r1), sample_index(&t_row(&m, a, s), &mut r2));
        }
    }

    #[test]
    fn errors_name_the_line_and_what_was_expected() {
        let base = "discount: 0.9\nstates: 2\nactions: a b\nobservations: 2\n";
        let cases = [
            ("T: c : 0 : 1 1.0\n", 5, "expected action"),
            ("T: a : 0 : 1 x\n", 5, "expected a transition probability, found `x`"),
            ("T: a : 0 : 1 -0.5\n", 5, "a transition probability must be ≥ 0, found -0.5"),
            ("T: a identity\nO: a uniform\nT: b\n1 0\n0\n", 9, "found the end of the file"),
            // A row no entry sets: named, as a whole-file problem.
            ("T: * identity\nO: a uniform\n", 0, "O: action `b`, end state `0`: the probabilities sum to 0"),
            ("T: * identity\nT: a : 0 0.5 0.4\nO: * uniform\n", 6, "sum to 0.9"),
            ("Q: a\n", 5, "expected `T:`"),
            ("T: a : 5 uniform\n", 5, "an index below 2"),
            // `identity` is a transition matrix only.
            ("T: * identity\nO: * identity\n", 6, "expected an observation probability, found `identity`"),
            ("T: * identity\nO: a : 0 : 9 1.0\n", 6, "an index below 2"),
            ("T: * identity\nO: * uniform\nR: a : 0 : 1 : 0 : x\n", 7, "expected a reward, found `x`"),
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
        let big = "discount: 0.5\nstates: 1000000\nactions: 5\nobservations: 2\n";
        let e = Pomdp::parse(big).unwrap_err().to_string();
        assert!(e.contains("5000000 (action, state) pairs") && e.contains("at most 2097152"), "{e}");
        // The limit is on entries the file sets: this wildcard sets
        // 9 × 2,000² = 3.6·10⁷ of them.
        let dense = "discount: 0.5\nstates: 2000\nactions: 9\nobservations: 2\nT: * : * : * 0.0005\n";
        let e = Pomdp::parse(dense).unwrap_err();
        assert_eq!(e.line, 5);
        assert!(e.message.contains("the file sets 36000000 entries of T, O and R (wildcards expanded"), "{e}");
    }

    /// `load` keeps the parse error's line in a typed error.
    #[test]
    fn load_errors_are_typed_and_keep_the_line() {
        let dir = std::env::temp_dir().join(format!("ooi-pomdp-load-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.pomdp");
        std::fs::write(&path, "discount: 0.9\nstates: 2\nactions: 2\nobservations: 2\nT: 0 : 0 : 7 1.0\n").unwrap();
        let e = load(path.to_str().unwrap()).unwrap_err();
        assert_eq!(e.line(), Some(5));
        assert!(matches!(&e, LoadError::Parse { error, .. } if error.line == 5));
        assert!(
            e.to_string().ends_with(
                "bad.pomdp: line 5: expected state (a name, an index below 2, or `*`), found `7`; states: 0, 1"
            ),
            "{e}"
        );
        let e = load(dir.join("missing.pomdp").to_str().unwrap()).unwrap_err();
        assert!(matches!(e, LoadError::Unreadable { .. }) && e.line().is_none());
        assert!(e.to_string().contains("not a shipped POMDP (tiger, load-unload, abab)"), "{e}");
        let s: String = e.into();
        assert!(s.contains("missing.pomdp"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

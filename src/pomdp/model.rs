//! The model: ⟨S, A, Ω, T, O, R, γ, b₀⟩ with T and O as sparse rows and R
//! stored at the level a file gives it.

use crate::Rng;
use rand::Rng as _;

/// An explicit POMDP.
///
/// T is stored as the rows `a·|S| + s` of a [`SparseRows`] over s′, O as the
/// rows `a·|S| + s′` over x; every row is a distribution. Read them with
/// [`Pomdp::transitions`], [`Pomdp::observation_probabilities`] and
/// [`Pomdp::reward`].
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
    /// b₀, a distribution over states.
    pub start: Vec<f64>,
    pub(super) t: SparseRows,
    pub(super) o: SparseRows,
    pub(super) r: Rewards,
}

impl Pomdp {
    /// T(s, a, ·): the non-zero `(s′, probability)`, by s′.
    pub fn transitions(&self, s: usize, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.t.row(a * self.states.len() + s)
    }

    /// O(a, s′, ·): the non-zero `(x, probability)`, by x.
    pub fn observation_probabilities(&self, a: usize, s2: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.o.row(a * self.states.len() + s2)
    }

    /// T(s, a, s′).
    pub fn transition(&self, s: usize, a: usize, s2: usize) -> f64 {
        self.t.get(a * self.states.len() + s, s2)
    }

    /// O(a, s′, x).
    pub fn observation(&self, a: usize, s2: usize, x: usize) -> f64 {
        self.o.get(a * self.states.len() + s2, x)
    }

    /// R(a, s, s′, x) (costs negated).
    #[inline]
    pub fn reward(&self, a: usize, s: usize, s2: usize, x: usize) -> f64 {
        self.r.get(a, s, s2, x)
    }

    /// The stored tables: T's rows `a·|S| + s`, O's rows `a·|S| + s′`, R.
    pub fn tables(&self) -> (&SparseRows, &SparseRows, &Rewards) {
        (&self.t, &self.o, &self.r)
    }

    /// Numbers stored for T, O and R, the model's size in memory over 8 to
    /// 12 bytes.
    pub fn n_entries(&self) -> usize {
        self.t.n_entries() + self.o.n_entries() + self.r.n_entries()
    }

    /// The non-zero `(s', x', T(s, a, s') · O(a, s', x'))` after `a` in `s`.
    pub fn outcomes(&self, s: usize, a: usize) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        self.transitions(s, a)
            .flat_map(move |(s2, pt)| self.observation_probabilities(a, s2).map(move |(x, po)| (s2, x, pt * po)))
    }

    /// Expected immediate reward `R(s, a) = Σ_{s'} T Σ_x O R`.
    pub fn expected_reward(&self, s: usize, a: usize) -> f64 {
        self.outcomes(s, a).map(|(s2, x, p)| p * self.reward(a, s, s2, x)).sum()
    }
}

/// Rows of probabilities in compressed form (CSR): row `i` holds the
/// non-zero entries `index[offsets[i]..offsets[i + 1]]`, sorted, with their
/// values, and `sums[i]` is their sum in that order.
#[derive(Clone, Debug, PartialEq)]
pub struct SparseRows {
    offsets: Vec<usize>,
    index: Vec<u32>,
    value: Vec<f64>,
    sums: Vec<f64>,
}

impl SparseRows {
    /// Compresses rows of (column, value) pairs sorted by column; zeros are
    /// dropped.
    pub(super) fn from_rows(rows: &[Vec<(u32, f64)>]) -> SparseRows {
        let n: usize = rows.iter().map(|r| r.iter().filter(|e| e.1 != 0.0).count()).sum();
        let mut m = SparseRows {
            offsets: Vec::with_capacity(rows.len() + 1),
            index: Vec::with_capacity(n),
            value: Vec::with_capacity(n),
            sums: Vec::with_capacity(rows.len()),
        };
        m.offsets.push(0);
        for row in rows {
            for &(j, v) in row.iter().filter(|e| e.1 != 0.0) {
                m.index.push(j);
                m.value.push(v);
            }
            m.offsets.push(m.index.len());
            m.sums.push(m.value[m.offsets[m.offsets.len() - 2]..].iter().sum());
        }
        m
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.sums.len()
    }

    /// Number of stored (non-zero) entries.
    pub fn n_entries(&self) -> usize {
        self.value.len()
    }

    /// The non-zero `(column, value)` of row `i`, by column.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.offsets[i]..self.offsets[i + 1];
        self.index[r.clone()].iter().map(|&j| j as usize).zip(self.value[r].iter().copied())
    }

    /// Entry (i, j), 0 when not stored.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let r = self.offsets[i]..self.offsets[i + 1];
        match self.index[r.clone()].binary_search(&(j as u32)) {
            Ok(k) => self.value[r.start + k],
            Err(_) => 0.0,
        }
    }

    /// Samples a column of row `i` with probability proportional to its
    /// value: the arithmetic of `sample_index` on the dense row (zeros add
    /// nothing to the sum or the running total), so a seed gives the same
    /// draws as with dense rows, in time proportional to the non-zeros.
    #[inline]
    pub fn sample(&self, i: usize, rng: &mut Rng) -> usize {
        let (a, b) = (self.offsets[i], self.offsets[i + 1]);
        let u: f64 = rng.random::<f64>() * self.sums[i];
        let mut acc = 0.0;
        for k in a..b {
            acc += self.value[k];
            if u < acc {
                return self.index[k] as usize;
            }
        }
        // Rounding left u at the total: the last non-zero, as sample_index.
        if b > a {
            self.index[b - 1] as usize
        } else {
            0
        }
    }
}

/// R(a, s, s′, x), stored at the level the file gives it. For each (a, s) a
/// value for every (s′, x), overridden for the end states listed in
/// `ends[a·|S| + s]` (sorted by s′), each of which may override single
/// observations. A file that writes `R: a : s : * : * v` stores one number
/// for (a, s); `R: a : s : s' : x v` one override. Later entries overwrite
/// earlier ones as in the format: a wider entry clears the narrower
/// overrides it covers.
#[derive(Clone, Debug, PartialEq)]
pub struct Rewards {
    n_states: usize,
    base: Vec<f64>,
    ends: Vec<Vec<EndReward>>,
}

#[derive(Clone, Debug, PartialEq)]
struct EndReward {
    end: u32,
    /// For every observation not in `by_observation`.
    value: f64,
    /// Sorted by observation.
    by_observation: Vec<(u32, f64)>,
}

impl Rewards {
    pub(super) fn new(n_actions: usize, n_states: usize) -> Rewards {
        Rewards { n_states, base: vec![0.0; n_actions * n_states], ends: vec![vec![]; n_actions * n_states] }
    }

    /// R(a, s, s′, x).
    #[inline]
    pub fn get(&self, a: usize, s: usize, s2: usize, x: usize) -> f64 {
        let i = a * self.n_states + s;
        let ends = &self.ends[i];
        if ends.is_empty() {
            return self.base[i];
        }
        match ends.binary_search_by_key(&(s2 as u32), |e| e.end) {
            Ok(k) => {
                let e = &ends[k];
                match e.by_observation.binary_search_by_key(&(x as u32), |o| o.0) {
                    Ok(j) => e.by_observation[j].1,
                    Err(_) => e.value,
                }
            }
            Err(_) => self.base[i],
        }
    }

    /// Numbers stored: one per (a, s), per override of an end state, and per
    /// override of an observation.
    pub fn n_entries(&self) -> usize {
        self.base.len() + self.ends.iter().flatten().map(|e| 1 + e.by_observation.len()).sum::<usize>()
    }

    /// `R: a : s : * : * v`.
    pub(super) fn set_all(&mut self, i: usize, v: f64) {
        self.base[i] = v;
        self.ends[i].clear();
    }

    /// The entry for end state `s2`, created with the (a, s) value.
    fn end(&mut self, i: usize, s2: usize) -> &mut EndReward {
        let ends = &mut self.ends[i];
        let k = match ends.binary_search_by_key(&(s2 as u32), |e| e.end) {
            Ok(k) => k,
            Err(k) => {
                ends.insert(k, EndReward { end: s2 as u32, value: self.base[i], by_observation: vec![] });
                k
            }
        };
        &mut ends[k]
    }

    /// `R: a : s : s' : * v`.
    pub(super) fn set_end(&mut self, i: usize, s2: usize, v: f64) {
        let e = self.end(i, s2);
        e.value = v;
        e.by_observation.clear();
    }

    /// `R: a : s : s' : x v`.
    pub(super) fn set_entry(&mut self, i: usize, s2: usize, x: usize, v: f64) {
        let e = self.end(i, s2);
        match e.by_observation.binary_search_by_key(&(x as u32), |o| o.0) {
            Ok(j) => e.by_observation[j].1 = v,
            Err(j) => e.by_observation.insert(j, (x as u32, v)),
        }
    }

    /// `R: a : s : s'` followed by one value per observation.
    pub(super) fn set_end_row(&mut self, i: usize, s2: usize, row: &[f64]) {
        // A row of equal values is an (a, s, s′) entry: store it as one.
        if row.iter().all(|&v| v == row[0]) {
            return self.set_end(i, s2, row[0]);
        }
        let e = self.end(i, s2);
        e.by_observation = row.iter().enumerate().map(|(x, &v)| (x as u32, v)).collect();
    }
}

/// Samples an index with probability proportional to `weights`.
pub(crate) fn sample_index(weights: &[f64], rng: &mut Rng) -> usize {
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

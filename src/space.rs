//! Observations described as parts, as Gymnasium's spaces are, and the one
//! featuriser that turns them into the networks' feature vector (and, where
//! every part is discrete, the observation's index).
//!
//! An [`Environment`](crate::Environment) with structured observations (a
//! grid and a direction, several discrete readings) describes them as a
//! [`Part`] tree and writes each observation through
//! [`ObservationSpace::featurise`] (or
//! `Observation::featurise`) from the raw values, in the parts' order;
//! Python's `ooi.Learner` builds the same [`ObservationSpace`] from a
//! Gymnasium space, so an environment gets the same features from Rust and
//! from Python.
//!
//! Features, part by part, concatenated in the tree's order (a `Dict`'s
//! entries in the order given; Python passes Gymnasium's `space.spaces`
//! order):
//!
//! | part | raw values | features |
//! |---|---|---|
//! | `Discrete { n, start }` | 1: the value `v` | one-hot of `v − start` (n) |
//! | `Box { len, scale: None }` | `len` reals | the values as they are |
//! | `Box { len, scale: Some((low, high)) }` | `len` values | `(v − low) / (high − low)`, in [0, 1] (integer images) |
//! | `MultiDiscrete { nvec, start }` | `nvec.len()` | one-hot of each `v_i − start_i` (Σ nvec) |
//! | `MultiBinary { n }` | `n` bits | the bits |
//! | `Tuple` / `Dict` | their parts' | their parts', in order |
//!
//! The index is the mixed-radix number of the discrete values (the first
//! component most significant): `MultiDiscrete([2, 3])` observation `(1, 2)`
//! has index `1·3 + 2 = 5`, of `2·3 = 6`. A space has an index when it is
//! made of `Discrete`, `MultiDiscrete` and `MultiBinary` parts under
//! `Tuple`s only (no `Box`, no `Dict`), with at most [`MAX_INDEXED`]
//! observations: option tables and initiation sets are indexed by it, and
//! they are vectors of that length.

/// Most observations an indexed space may have: option tables and OOI
/// filters hold one entry per observation.
pub const MAX_INDEXED: usize = 1 << 16;

/// One part of an observation, or the whole, as Gymnasium's spaces.
#[derive(Clone, Debug, PartialEq)]
pub enum Part {
    /// One of `n` values `start, …, start + n − 1`: one-hot.
    Discrete {
        /// Number of values.
        n: usize,
        /// The first value.
        start: i64,
    },
    /// `len` values (a flattened array): as they are, or scaled to [0, 1]
    /// from per-value bounds `(low, high)` (for integer arrays: images).
    Box {
        /// Number of values.
        len: usize,
        /// `(low, high)`, each of length `len`, to scale by; `None` keeps
        /// the values.
        scale: Option<(Vec<f32>, Vec<f32>)>,
    },
    /// Discrete components, value `i` among `nvec[i]` from `start[i]`:
    /// one-hot each.
    MultiDiscrete {
        /// Values of each component.
        nvec: Vec<usize>,
        /// First value of each component (same length as `nvec`).
        start: Vec<i64>,
    },
    /// `n` bits, 0 or 1: as they are.
    MultiBinary {
        /// Number of bits.
        n: usize,
    },
    /// Parts in order.
    Tuple(Vec<Part>),
    /// Named parts in order.
    Dict(Vec<(String, Part)>),
}

/// What is wrong with a space or with an observation of it. `path` names
/// the part (`image`, `0.mission`, empty for the whole).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SpaceError {
    /// A part that cannot be described: zero values, bounds of the wrong
    /// length or not finite, `high` below `low`.
    #[error("part `{path}`: {problem}")]
    BadPart {
        /// The part.
        path: String,
        /// What is wrong.
        problem: String,
    },
    /// [`ObservationSpace::featurise`] got the wrong number of raw values
    /// (or a feature buffer of the wrong length).
    #[error("an observation of {found} values, the space has {expected}")]
    WrongLength {
        /// [`ObservationSpace::n_values`] (or `n_features`).
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A discrete value outside its part's range.
    #[error("part `{path}`: value {value} is outside {range}")]
    OutOfRange {
        /// The part (and component, `[i]`).
        path: String,
        /// The value found.
        value: f64,
        /// The values allowed, such as `0..=3`.
        range: String,
    },
}

/// One leaf of the tree, compiled: where its raw values and features are.
#[derive(Clone, Debug, PartialEq)]
pub struct Leaf {
    /// Where the part is (`image`, `1`, `obs.grid`; empty for the root).
    pub path: String,
    /// The part (never a `Tuple` or `Dict`).
    pub part: Part,
    /// First raw value of the part in [`ObservationSpace::featurise`]'s input.
    pub value_offset: usize,
    /// First feature of the part.
    pub feature_offset: usize,
}

/// A [`Part`] tree compiled once into leaves with their offsets; its
/// [`featurise`](ObservationSpace::featurise) runs every step and allocates
/// nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct ObservationSpace {
    root: Part,
    leaves: Vec<Leaf>,
    n_values: usize,
    n_features: usize,
    /// Radix of each raw value, when the space is indexed.
    radices: Option<Vec<usize>>,
    n_observations: Option<usize>,
}

fn bad(path: &str, problem: impl Into<String>) -> SpaceError {
    SpaceError::BadPart { path: path.to_string(), problem: problem.into() }
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_string()
    } else {
        format!("{path}.{name}")
    }
}

impl ObservationSpace {
    /// The space of `root`, checked.
    pub fn new(root: Part) -> Result<ObservationSpace, SpaceError> {
        let mut space = ObservationSpace {
            root: root.clone(),
            leaves: Vec::new(),
            n_values: 0,
            n_features: 0,
            radices: Some(Vec::new()),
            n_observations: None,
        };
        space.compile(&root, "")?;
        if space.n_features == 0 {
            return Err(bad("", "the observation has no features"));
        }
        if let Some(r) = &space.radices {
            let n = r.iter().try_fold(1usize, |acc, &k| acc.checked_mul(k).filter(|&p| p <= MAX_INDEXED));
            match n {
                Some(n) => space.n_observations = Some(n),
                None => space.radices = None,
            }
        }
        Ok(space)
    }

    fn compile(&mut self, part: &Part, path: &str) -> Result<(), SpaceError> {
        let (values, features) = match part {
            Part::Tuple(parts) => {
                for (i, p) in parts.iter().enumerate() {
                    self.compile(p, &join(path, &i.to_string()))?;
                }
                return Ok(());
            }
            Part::Dict(parts) => {
                self.radices = None;
                for (name, p) in parts {
                    self.compile(p, &join(path, name))?;
                }
                return Ok(());
            }
            Part::Discrete { n, .. } => {
                if *n == 0 {
                    return Err(bad(path, "Discrete(0) has no value"));
                }
                if let Some(r) = &mut self.radices {
                    r.push(*n);
                }
                (1, *n)
            }
            Part::MultiDiscrete { nvec, start } => {
                if nvec.is_empty() || nvec.contains(&0) {
                    return Err(bad(path, format!("MultiDiscrete({nvec:?}) needs components of at least one value")));
                }
                if start.len() != nvec.len() {
                    return Err(bad(path, format!("{} starts for {} components", start.len(), nvec.len())));
                }
                if let Some(r) = &mut self.radices {
                    r.extend(nvec);
                }
                (nvec.len(), nvec.iter().sum())
            }
            Part::MultiBinary { n } => {
                if *n == 0 {
                    return Err(bad(path, "MultiBinary(0) has no bit"));
                }
                if let Some(r) = &mut self.radices {
                    r.extend(std::iter::repeat_n(2, *n));
                }
                (*n, *n)
            }
            Part::Box { len, scale } => {
                self.radices = None;
                if *len == 0 {
                    return Err(bad(path, "a Box of no value"));
                }
                if let Some((low, high)) = scale {
                    if low.len() != *len || high.len() != *len {
                        return Err(bad(path, format!("bounds of {} and {} values for {len}", low.len(), high.len())));
                    }
                    if let Some(i) =
                        (0..*len).find(|&i| !(low[i].is_finite() && high[i].is_finite() && high[i] >= low[i]))
                    {
                        return Err(bad(
                            path,
                            format!(
                                "value {i} has bounds [{}, {}]: scaling needs finite bounds, low ≤ high",
                                low[i], high[i]
                            ),
                        ));
                    }
                }
                (*len, *len)
            }
        };
        self.leaves.push(Leaf {
            path: path.to_string(),
            part: part.clone(),
            value_offset: self.n_values,
            feature_offset: self.n_features,
        });
        self.n_values += values;
        self.n_features += features;
        Ok(())
    }

    /// The tree the space was made of.
    pub fn root(&self) -> &Part {
        &self.root
    }
    /// The parts that hold values, in order, with their offsets.
    pub fn leaves(&self) -> &[Leaf] {
        &self.leaves
    }
    /// Raw values an observation has ([`featurise`](Self::featurise)'s input).
    pub fn n_values(&self) -> usize {
        self.n_values
    }
    /// Length of the feature vector.
    pub fn n_features(&self) -> usize {
        self.n_features
    }
    /// Number of observations, for an indexed space (see the module doc).
    pub fn n_observations(&self) -> Option<usize> {
        self.n_observations
    }
    /// Number of discrete components of an indexed space (the length of a
    /// tuple that names an observation).
    pub fn n_components(&self) -> Option<usize> {
        self.radices.as_ref().map(Vec::len)
    }

    /// The index of the discrete values `values` (one per component, each
    /// from 0), or `None` if a value is out of range or the space is not
    /// indexed.
    pub fn index_of(&self, values: &[usize]) -> Option<usize> {
        let r = self.radices.as_ref()?;
        if values.len() != r.len() {
            return None;
        }
        values.iter().zip(r).try_fold(0usize, |acc, (&v, &k)| (v < k).then_some(acc * k + v))
    }

    /// Writes the features of the observation whose raw values are
    /// `values` (in the leaves' order: a `Discrete`'s value, a `Box`'s
    /// values flattened, a `MultiDiscrete`'s components, a `MultiBinary`'s
    /// bits) into `features`, of [`n_features`](Self::n_features) entries;
    /// returns its index where the space has one (else `None`).
    pub fn featurise(&self, values: &[f64], features: &mut [f32]) -> Result<Option<usize>, SpaceError> {
        if values.len() != self.n_values {
            return Err(SpaceError::WrongLength { expected: self.n_values, found: values.len() });
        }
        if features.len() != self.n_features {
            return Err(SpaceError::WrongLength { expected: self.n_features, found: features.len() });
        }
        let mut index = 0usize;
        for leaf in &self.leaves {
            let v = &values[leaf.value_offset..];
            let f = &mut features[leaf.feature_offset..];
            match &leaf.part {
                Part::Discrete { n, start } => {
                    let x = discrete(v[0], *start, *n, &leaf.path)?;
                    f[..*n].fill(0.0);
                    f[x] = 1.0;
                    index = index.wrapping_mul(*n).wrapping_add(x);
                }
                Part::MultiDiscrete { nvec, start } => {
                    let mut at = 0;
                    for (i, (&n, &s)) in nvec.iter().zip(start).enumerate() {
                        let x = discrete(v[i], s, n, &format!("{}[{i}]", leaf.path))?;
                        f[at..at + n].fill(0.0);
                        f[at + x] = 1.0;
                        at += n;
                        index = index.wrapping_mul(n).wrapping_add(x);
                    }
                }
                Part::MultiBinary { n } => {
                    for i in 0..*n {
                        let x = discrete(v[i], 0, 2, &format!("{}[{i}]", leaf.path))?;
                        f[i] = x as f32;
                        index = index.wrapping_mul(2).wrapping_add(x);
                    }
                }
                Part::Box { len, scale: None } => {
                    for (f, &x) in f[..*len].iter_mut().zip(v) {
                        *f = x as f32;
                    }
                }
                Part::Box { len, scale: Some((low, high)) } => {
                    for i in 0..*len {
                        let range = high[i] - low[i];
                        f[i] = if range > 0.0 { (v[i] as f32 - low[i]) / range } else { 0.0 };
                    }
                }
                Part::Tuple(_) | Part::Dict(_) => unreachable!("leaves hold values"),
            }
        }
        Ok(self.n_observations.map(|_| index))
    }
}

/// `v` as a value of `0..n` once `start` is taken off.
fn discrete(v: f64, start: i64, n: usize, path: &str) -> Result<usize, SpaceError> {
    let x = v - start as f64;
    if x.fract() == 0.0 && x >= 0.0 && x < n as f64 {
        Ok(x as usize)
    } else {
        let last = start + n as i64 - 1;
        Err(SpaceError::OutOfRange { path: path.to_string(), value: v, range: format!("{start}..={last}") })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn features(space: &ObservationSpace, values: &[f64]) -> (Vec<f32>, Option<usize>) {
        let mut features = vec![9.0; space.n_features()];
        let index = space.featurise(values, &mut features).unwrap();
        (features, index)
    }

    #[test]
    fn discrete_is_one_hot_and_its_own_index() {
        let s = ObservationSpace::new(Part::Discrete { n: 3, start: 1 }).unwrap();
        assert_eq!(features(&s, &[2.0]), (vec![0.0, 1.0, 0.0], Some(1)));
        assert_eq!(s.n_observations(), Some(3));
    }

    #[test]
    fn multi_discrete_is_one_hot_per_component_and_indexed_mixed_radix() {
        let s = ObservationSpace::new(Part::MultiDiscrete { nvec: vec![2, 3], start: vec![0, -1] }).unwrap();
        // (1, 1) from starts (0, -1) is (1, 2): index 1·3 + 2 = 5 of 6.
        assert_eq!(features(&s, &[1.0, 1.0]), (vec![0.0, 1.0, 0.0, 0.0, 1.0], Some(5)));
        assert_eq!(s.n_observations(), Some(6));
        assert_eq!(s.n_components(), Some(2));
        assert_eq!(s.index_of(&[1, 2]), Some(5));
        assert_eq!(s.index_of(&[2, 0]), None);
    }

    #[test]
    fn a_tuple_of_discretes_is_indexed_in_order() {
        let s = ObservationSpace::new(Part::Tuple(vec![
            Part::Discrete { n: 2, start: 0 },
            Part::Discrete { n: 4, start: 0 },
            Part::MultiBinary { n: 1 },
        ]))
        .unwrap();
        // (1, 3, 1): ((1·4) + 3)·2 + 1 = 15 of 16.
        assert_eq!(features(&s, &[1.0, 3.0, 1.0]), (vec![0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0], Some(15)));
        assert_eq!(s.n_observations(), Some(16));
    }

    #[test]
    fn an_integer_box_is_scaled_from_its_bounds_and_a_dict_is_not_indexed() {
        let image = Part::Box { len: 3, scale: Some((vec![0.0; 3], vec![255.0, 255.0, 10.0])) };
        let s = ObservationSpace::new(Part::Dict(vec![
            ("direction".into(), Part::Discrete { n: 4, start: 0 }),
            ("image".into(), image),
            ("position".into(), Part::Box { len: 2, scale: None }),
        ]))
        .unwrap();
        let (f, index) = features(&s, &[3.0, 0.0, 255.0, 5.0, -1.5, 2.0]);
        assert_eq!(f, vec![0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.5, -1.5, 2.0]);
        assert_eq!(index, None);
        assert_eq!(s.n_observations(), None);
        let paths: Vec<&str> = s.leaves().iter().map(|l| l.path.as_str()).collect();
        assert_eq!(paths, ["direction", "image", "position"]);
        assert_eq!(s.leaves()[2].feature_offset, 7);
    }

    #[test]
    fn bad_values_and_parts_name_the_part() {
        let s = ObservationSpace::new(Part::Dict(vec![(
            "grid".into(),
            Part::MultiDiscrete { nvec: vec![2, 2], start: vec![0, 0] },
        )]))
        .unwrap();
        let mut f = vec![0.0; 4];
        assert_eq!(
            s.featurise(&[0.0, 2.0], &mut f).unwrap_err().to_string(),
            "part `grid[1]`: value 2 is outside 0..=1"
        );
        assert_eq!(s.featurise(&[0.0], &mut f).unwrap_err(), SpaceError::WrongLength { expected: 2, found: 1 });
        assert_eq!(
            s.featurise(&[0.0, 1.0], &mut [0.0; 3]).unwrap_err(),
            SpaceError::WrongLength { expected: 4, found: 3 }
        );
        let e = ObservationSpace::new(Part::Tuple(vec![Part::Box {
            len: 1,
            scale: Some((vec![0.0], vec![f32::INFINITY])),
        }]))
        .unwrap_err();
        assert!(e.to_string().starts_with("part `0`: value 0 has bounds [0, inf]"), "{e}");
        assert!(ObservationSpace::new(Part::Tuple(vec![])).is_err());
    }

    /// A box is scaled by `(v − low) / (high − low)` per value, and a value
    /// whose bounds meet is 0 (not NaN); `n_values` counts every raw value.
    #[test]
    fn a_box_is_scaled_from_low_and_a_point_box_is_zero() {
        let s = ObservationSpace::new(Part::Tuple(vec![
            Part::Discrete { n: 2, start: 0 },
            Part::Box { len: 3, scale: Some((vec![-1.0, 2.0, 10.0], vec![1.0, 2.0, 14.0])) },
        ]))
        .unwrap();
        assert_eq!(s.n_values(), 4);
        assert_eq!(s.n_features(), 5);
        let (f, _) = features(&s, &[1.0, 0.5, 2.0, 13.0]);
        assert_eq!(f, vec![0.0, 1.0, 0.75, 0.0, 0.75]);
    }

    /// Each condition of a malformed part is refused on its own: an empty
    /// MultiDiscrete as well as one with a component of no value, and a
    /// box whose high bounds alone have the wrong length.
    #[test]
    fn each_malformed_part_is_refused_alone() {
        let refused = |p: Part| ObservationSpace::new(p).unwrap_err().to_string();
        assert!(refused(Part::MultiDiscrete { nvec: vec![], start: vec![] }).contains("MultiDiscrete([])"));
        assert!(refused(Part::MultiDiscrete { nvec: vec![3, 0], start: vec![0, 0] }).contains("MultiDiscrete([3, 0])"));
        let e = refused(Part::Box { len: 2, scale: Some((vec![0.0, 0.0], vec![1.0])) });
        assert!(e.contains("bounds of 2 and 1 values for 2"), "{e}");
        let e = refused(Part::Box { len: 2, scale: Some((vec![0.0], vec![1.0, 1.0])) });
        assert!(e.contains("bounds of 1 and 2 values for 2"), "{e}");
    }

    #[test]
    fn too_many_observations_leave_the_space_unindexed() {
        let s = ObservationSpace::new(Part::MultiBinary { n: 17 }).unwrap();
        assert_eq!(s.n_observations(), None);
        assert_eq!(s.n_features(), 17);
        let s = ObservationSpace::new(Part::MultiBinary { n: 16 }).unwrap();
        assert_eq!(s.n_observations(), Some(MAX_INDEXED));
    }
}

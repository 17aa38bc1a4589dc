//! Explicit finite POMDPs ⟨S, A, Ω, T, O, R, γ, b₀⟩, read from the `.pomdp`
//! file format of Cassandra (pomdp.org), and run as an [`Environment`](crate::Environment).
//!
//! The reader accepts the whole format: `discount`, `values: reward|cost`,
//! `states`/`actions`/`observations` as a count or a list of names, `start:`
//! as a distribution, `uniform`, a state, or `include:`/`exclude:` lists, and
//! `T:`/`O:`/`R:` entries as single entries, rows, whole matrices, `identity`
//! or `uniform`, with `*` wildcards; `#` starts a comment. Later entries
//! overwrite earlier ones. Errors name the line and what was expected.
//!
//! Beyond the format's page, it accepts what the classic files contain
//! (docs/pomdp-format.md lists it): `values: rewards`/`costs`; a colon
//! before the value of a single entry (`T: a : s : s' : 0.5`); and rows of
//! T and O, and b₀, that sum to 1 within [`SUM_TOLERANCE`] (files printed
//! with 6 decimals sum to 0.999999 or 1.000008), which are divided by their
//! sum. Rows within [`EXACT_SUM`] of 1, the rounding of exact decimals in
//! f64, are kept as written, so such files read bit for bit as before.
//!
//! **Storage.** T and O are sparse rows ([`SparseRows`]) and R is stored at
//! the level the file gives it ([`Rewards`]: by (a, s), (a, s, s′) or
//! (a, s, s′, x)), so memory follows the entries the file sets, not
//! |A|·|S|²·|Ω|: Pineau's Tag (870 states) takes a few hundred kilobytes. The
//! remaining limits ([`MAX_ENTRIES`], [`MAX_ROWS`]) are on what the file
//! sets, and their messages say so.
//!
//! **As an environment.** The state starts from b₀; the first observation is
//! drawn from `O(· | s₀, a₀)` with a₀ the first action (the format has no
//! separate initial observation; for the many files whose observations do not
//! depend on the action this is the start state's own observation). Each
//! step samples `s' ~ T(s, a, ·)`, `x' ~ O(a, s', ·)`, and pays `R(a, s, s', x')`.
//! Episodes never terminate; they are truncated after `max_steps` steps.

mod env;
mod model;
mod parse;

pub use env::PomdpEnv;
pub(crate) use model::sample_index;
pub use model::{Pomdp, Rewards, SparseRows};
pub use parse::{load, LoadError, PomdpError, BUILT_IN, EXACT_SUM, MAX_ENTRIES, MAX_ROWS, SUM_TOLERANCE};

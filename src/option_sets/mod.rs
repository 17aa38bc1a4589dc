//! The option sets the paper designs for its environments, with their OOIs.
//!
//! Kept apart from `envs`: an environment knows nothing of options, and an
//! option set is the designer's knowledge of a task, not part of the task.

pub mod dial;
pub mod duplicated_input;
pub mod khepera;
pub mod khepera_continuous;
pub mod object_gathering;
pub mod pomdp;
pub mod treemaze;

/// The options that may start after `name` ends, by name, for an
/// observation without an index (`top_mask(None, …)`): the OOIs as the
/// designs' tests read them.
#[cfg(test)]
pub(crate) fn followers(set: &crate::OptionSet, name: &str) -> Vec<String> {
    let j = set.find(name).unwrap();
    let mut mask = vec![0.0; set.n_outputs()];
    set.top_mask(None, Some(j), &mut mask);
    (0..set.n_options()).filter(|&i| mask[i] > 0.0).map(|i| set.options()[i].name.clone()).collect()
}

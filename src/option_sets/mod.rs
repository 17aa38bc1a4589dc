//! The option sets the paper designs for its environments, with their OOIs.
//!
//! Kept apart from `envs`: an environment knows nothing of options, and an
//! option set is the designer's knowledge of a task, not part of the task.

pub mod duplicated_input;
pub mod khepera;
pub mod object_gathering;
pub mod pomdp;
pub mod treemaze;

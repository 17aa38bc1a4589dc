//! The paper's environments, one file each; Dial, a continuous-action task
//! whose best actions are known in closed form; Khepera on continuous
//! wheel speeds; and [`history::History`], any of them seen through its
//! last K steps.

pub mod dial;
pub mod duplicated_input;
pub mod history;
pub mod khepera;
pub mod khepera_continuous;
pub mod object_gathering;
pub mod treemaze;

pub use dial::Dial;
pub use duplicated_input::{DuplicatedInput, DuplicatedInputConfig};
pub use khepera::{Khepera, KheperaActions, KheperaConfig};
pub use khepera_continuous::KheperaContinuous;
pub use object_gathering::{ObjectGathering, ObjectGatheringConfig};
pub use treemaze::{TreeMaze, TreeMazeConfig};

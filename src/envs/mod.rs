//! The paper's environments, one file each.

pub mod duplicated_input;
pub mod object_gathering;
pub mod treemaze;

pub use duplicated_input::{DuplicatedInput, DuplicatedInputConfig};
pub use object_gathering::{ObjectGathering, ObjectGatheringConfig};
pub use treemaze::{TreeMaze, TreeMazeConfig};

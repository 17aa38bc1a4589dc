//! The paper's environments, one file each.

pub mod duplicated_input;
pub mod khepera;
pub mod object_gathering;
pub mod treemaze;

pub use duplicated_input::{DuplicatedInput, DuplicatedInputConfig};
pub use khepera::{Khepera, KheperaConfig};
pub use object_gathering::{ObjectGathering, ObjectGatheringConfig};
pub use treemaze::{TreeMaze, TreeMazeConfig};

//! The paper's environments, one file each.

pub mod object_gathering;
pub mod treemaze;

pub use object_gathering::{ObjectGathering, ObjectGatheringConfig};
pub use treemaze::{TreeMaze, TreeMazeConfig};

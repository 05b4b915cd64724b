//! ROS 2 YAML launch files run without a ROS install: the format (`file`), its substitutions
//! (`substitution`, `python_expr` for `$(eval)`), ament package lookup (`ament`), ros2 launch's scoping
//! rules resolving a file into process specs (`resolve`), and a supervisor that runs them.

pub mod ament;
pub mod file;
pub mod python_expr;
pub mod resolve;
pub mod substitution;
pub mod supervise;

pub use resolve::{resolve, resolve_all, ProcessSpec, Resolved};

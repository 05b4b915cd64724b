//! ROS 2 YAML launch files run without ROS: the file format (`launch:` with `arg`, `let`, `node`,
//! `executable`, `include`, `$(var)` / `$(env)` / `$(dirname)` substitutions) resolved into process
//! specs, and a supervisor that runs them.

pub mod file;
pub mod supervise;

pub use file::{resolve, ProcessSpec};

//! Classical multi-agent path finding on a generic graph: EECBS, MAPF-LNS2, PIBT, prioritized
//! planning (space-time A*, SIPP, collision-first SIPPS), MovingAI parsers and an independent
//! validator. Entry point: [`solve`].

pub mod conflict;
pub mod constraints;
pub mod deadline;
pub mod eecbs;
pub mod graph;
pub mod hash;
pub mod instance;
pub mod lns2;
pub mod movingai;
pub mod path_table;
pub mod pibt;
pub mod prioritized;
pub mod sipp;
pub mod sipps;
pub mod solver;
pub mod space_time_astar;
pub mod validator;

pub use conflict::{Conflict, ConflictKind, Constraint};
pub use constraints::AgentConstraints;
pub use deadline::Deadline;
pub use graph::{Cost, Graph, UNREACHABLE};
pub use instance::Instance;
pub use movingai::{MovingAiMap, ScenAgent, Scenario};
pub use path_table::PathTable;
pub use prioritized::LowLevel;
pub use sipp::Sipp;
pub use sipps::Sipps;
pub use solver::{solve, MapfError, Solution, SolveOptions, Solver, SolverFailure};
pub use space_time_astar::{Avoid, FoundPath, SearchFailure, SpaceTimeAStar};
pub use validator::{validate, SolutionStats, ValidationError};

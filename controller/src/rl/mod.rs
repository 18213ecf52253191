//! Reinforcement learning (thesis chapter 3): linear SARSA(λ) over RBF or tile features, and
//! fitted Q-iteration with Extra-Trees, proven on published benchmarks before the HOAP-2.
//!
//! - [`env`]: the environment interface; [`envs`]: MountainCar, CartPole, Acrobot,
//!   car-on-the-hill;
//! - [`features`], [`rbf`], [`tiles`]: linear features; [`policy`]: ε-greedy and softmax;
//! - [`sarsa`]: SARSA(λ); [`extra_trees`]: Extra-Trees regression; [`fqi`]: fitted Q-iteration;
//! - [`curve`]: learning curves; [`agent_file`]: versioned agent files;
//! - [`bench`]: `controller rl bench-env`.

pub mod agent_file;
pub mod bench;
pub mod curve;
pub mod env;
pub mod envs;
pub mod extra_trees;
pub mod features;
pub mod fqi;
pub mod policy;
pub mod rbf;
pub mod sarsa;
pub mod tiles;

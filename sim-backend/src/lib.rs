//! The simulated HOAP-2: a rapier3d model of the robot behind [`proto::backend::Backend`].
//!
//! Not built yet: the model, the episode API and the vendor-trajectory playback arrive with the
//! simulation issue. Until then this crate exports nothing, and `robot-server --backend sim`
//! refuses to start with an error that says so.

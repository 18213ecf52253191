//! The subcommands of the `controller` binary that need more than a few lines.

pub mod balance;

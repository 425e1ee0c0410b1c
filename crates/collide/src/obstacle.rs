//! obstacle

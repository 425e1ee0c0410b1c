//! Procedural closed surfaces centred at the origin.

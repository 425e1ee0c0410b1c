//! The generalised winding number.

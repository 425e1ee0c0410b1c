//! tet_tet

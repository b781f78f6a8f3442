//! mapf

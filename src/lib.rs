//! Hosts tests/ and benches/.

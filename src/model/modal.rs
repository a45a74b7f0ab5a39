//! Modal analysis of the block structure (SPEC §1 "Modal analysis").

//! ISO 2631-1 and EN 12299 frequency weightings (SPEC §3.2, §3.3).

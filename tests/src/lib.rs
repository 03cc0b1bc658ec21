//! Cross-crate integration tests of sds live under `tests/`; this library holds their shared helpers.

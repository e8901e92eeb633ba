//! The `radartrack` command as a library, so that end-to-end tests can build the same binary.

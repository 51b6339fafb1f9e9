//! Headless GUI snapshot tests (feature `snapshots`).

"""Sample collection: the crash-safe SQLite journal, the collection loop, and export."""

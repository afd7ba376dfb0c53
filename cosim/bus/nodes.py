"""The real nodes (filled below)."""

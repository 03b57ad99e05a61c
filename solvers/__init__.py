"""Command-line drivers of gsph (installed as console scripts)."""

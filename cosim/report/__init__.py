"""Report: run log, summary, plots, animation, map drawings."""

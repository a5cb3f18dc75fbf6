"""Run metrics: errors, control effort, path lengths, clearances."""

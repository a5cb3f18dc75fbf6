"""The part of microbot-arena that runs on both backends: perception, planning,
safety, control, metrics and the runtime loop. It never imports the twin, the
hardware adapters or a GUI."""

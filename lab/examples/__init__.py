"""Programs to start from: copy one, change it, ``arena lab check`` it."""

"""The lab: anyone's program or trained policy, checked on the twin, queued for the table."""

"""The emulated table: the twin dressed as the real table's devices (a serial port, an MJPEG
camera, the robots' firmware), for tests and bring-up without a table."""

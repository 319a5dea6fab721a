"""The real UR5e: RTDE, the servo protocol, and a loopback controller
emulator to rehearse against."""

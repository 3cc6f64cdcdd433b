"""differentialrobot-serial: a real differential base over a serial line (Create 2 OI, or the line protocol)."""

"""Emulated devices for the drivers without hardware: rc-base-emulator (a serial base on a pseudo-terminal)."""

"""rc-teleop as a process for the tests: its output collected in a thread (a pipe or a pty master), its command
line, and a teleop whose stdin and stdout are pipes (``PipedTeleop``). Used by the teleop tests and by the serial
driver's, which drive an emulated base with it."""

from __future__ import annotations

import os
import select
import subprocess
import sys
import threading


class Output:
    """Collects a process's output (a pipe or a pty master) in a thread, so it never blocks."""

    def __init__(self, fd: int) -> None:
        self.fd, self.data, self.done = fd, b"", threading.Event()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        while not self.done.is_set():
            if select.select([self.fd], [], [], 0.05)[0]:
                try:
                    chunk = os.read(self.fd, 4096)
                except OSError:
                    return
                if not chunk:
                    return
                self.data += chunk

    @property
    def text(self) -> str:
        return self.data.decode(errors="replace")


def teleop_argv(port: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "rclaser.tools.operator.teleop", "--connect", f"tcp/127.0.0.1:{port}",
            "--no-scouting", *extra]


class PipedTeleop:
    """rc-teleop with its stdin and stdout on pipes."""

    def __init__(self, port: int, *extra: str) -> None:
        self.proc = subprocess.Popen(teleop_argv(port, *extra), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        self.out = Output(self.proc.stdout.fileno())

    def send(self, text: str) -> None:
        self.proc.stdin.write(text.encode())
        self.proc.stdin.flush()

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(5)
        self.out.done.set()

"""The generic component runtime: .conf keys, Zenoh session, serving, proxies, discovery."""

from .component import Runtime, StreamPublisher, Worker
from .conf import Config, ConfigError, Param
from .main import run_component
from .rpc import ProxyUnavailable, RemoteError

__all__ = ["Config", "ConfigError", "Param", "ProxyUnavailable", "RemoteError", "Runtime",
           "StreamPublisher", "Worker", "run_component"]

"""RoboComp ``.conf`` files: ``Key = value`` lines, ``#`` comments, dotted keys, numbered
families (``RGBDProxy1``, ``RGBDID1``, ...), checked against each component's declared keys.

Errors name the file, the line and the key. Unknown keys warn with the closest known key;
``Ice.*`` keys warn and are ignored (they have no meaning over Zenoh).
"""

from __future__ import annotations

import difflib
import logging
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

log = logging.getLogger("rclaser.conf")

_TRUE = {"true", "1", "yes", "on"}
_FALSE = {"false", "0", "no", "off"}
#: RoboComp proxy string: ``identity:tcp -h host -p port`` (endpoint part optional).
_PROXY = re.compile(r"^\s*([^:\s]+)\s*(?::\s*(\w+)(\s.*)?)?$")


class ConfigError(Exception):
    """A bad configuration: unreadable file, malformed line, missing or wrong value."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None,
                 key: str | None = None) -> None:
        where = path or "<conf>"
        if line:
            where += f":{line}"
        super().__init__(f"{where}: {key + ': ' if key else ''}{message}")
        self.path, self.line, self.key = path, line, key


@dataclass(frozen=True)
class Entry:
    """One ``Key = value`` setting: from a line of the ``.conf`` (origin ''), or from elsewhere --
    a deployment file's shared settings (``shared``: only components that declare the key take
    it) or the command line -- named by ``origin``, whose folder relative paths resolve against."""

    key: str
    value: str
    line: int | None
    origin: str = ""
    shared: bool = False
    folder: str = ""  #: where its relative paths resolve, when not its origin's folder

    def base_folder(self, conf_path: str) -> Path:
        """The folder this setting's relative paths resolve against."""
        return Path(self.folder or Path(self.origin or conf_path).resolve().parent)

    def where(self, conf_path: str) -> str:
        """'file:line' of this setting."""
        path = self.origin or conf_path
        return f"{path}:{self.line}" if self.line else path


@dataclass
class ConfFile:
    """The raw entries of a ``.conf`` file, in file order (a repeated key: the last wins)."""

    path: str
    entries: dict[str, Entry] = field(default_factory=dict)

    @property
    def folder(self) -> Path:
        """Folder of the file, for resolving relative paths."""
        return Path(self.path).resolve().parent

    def folder_of(self, key: str) -> Path:
        """Folder relative paths of ``key``'s value resolve against: its origin's (the .conf's by default)."""
        entry = self.entries.get(key)
        return entry.base_folder(self.path) if entry is not None else self.folder

    def merged(self, entries: Iterable[Entry], *, override: bool) -> ConfFile:
        """A copy with ``entries`` added. ``override``: they replace the file's (command-line ``--set``);
        otherwise they fill keys the file does not set, and one the file sets to another value is a
        ConfigError naming both places (a shared setting is stated once)."""
        out = ConfFile(self.path, dict(self.entries))
        for entry in entries:
            mine = out.entries.get(entry.key)
            if mine is not None and not override:
                if mine.value != entry.value:
                    raise ConfigError(f"set to {mine.value!r} here and to {entry.value!r} in "
                                      f"{entry.where(self.path)}: state it once", path=self.path, line=mine.line,
                                      key=entry.key)
                continue
            out.entries[entry.key] = entry
        return out


def parse_conf_text(text: str, *, path: str = "<conf>") -> ConfFile:
    """Parse ``.conf`` text; ConfigError naming file and line for a line that is not
    blank, a comment or ``Key = value``."""
    conf = ConfFile(path)
    # lines end at '\n' alone, as an editor (and read_utf8) count them: str.splitlines() also ends one at '\r',
    # a form feed or U+2028, and every error after such a character named the wrong line
    for number, raw in enumerate(text.split("\n"), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        hash_at = re.search(r"\s#", line)  # a '#' after white space starts a comment
        if hash_at:
            line = line[: hash_at.start()].strip()
        key, sep, value = line.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or re.search(r"\s", key):
            raise ConfigError(f"expected 'Key = value', got {raw.strip()!r}", path=path, line=number)
        if key in conf.entries:
            log.warning("%s:%d: %s repeated (first on line %d); the last value wins",
                        path, number, key, conf.entries[key].line)
        conf.entries[key] = Entry(key, value, number)
    return conf


def read_utf8(path: str | Path) -> tuple[str, int | None, str]:
    """A UTF-8 text file: (text, None, ''), or ('', line, problem) for bytes that are not UTF-8 (the
    line of the first bad byte); OSError if it cannot be read."""
    data = Path(path).read_bytes()
    try:
        return data.decode("utf-8"), None, ""
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        return "", line, f"not UTF-8 text: byte 0x{data[exc.start]:02x} cannot be decoded ({exc.reason})"


def load_conf(path: str | Path) -> ConfFile:
    """Read and parse a ``.conf`` file; ConfigError (with the line, for bytes that are not UTF-8) if it
    cannot be read."""
    try:
        text, line, problem = read_utf8(path)
    except OSError as exc:
        raise ConfigError(f"cannot read the configuration file: {exc.strerror or exc}", path=str(path)) from None
    if problem:
        raise ConfigError(problem, path=str(path), line=line)
    return parse_conf_text(text, path=str(path))


@dataclass(frozen=True)
class Param:
    """A declared ``.conf`` key.

    key: the exact key, or a family pattern with ``{n}`` (``RGBDProxy{n}`` matches
    ``RGBDProxy1``, ``RGBDProxy2``, ...). kind: 'int', 'float', 'bool', 'str', 'path'
    (resolved relative to the .conf folder), 'list' (comma-separated strings) or 'proxy'
    (a component name, or RoboComp's ``identity:tcp -h host -p port``: the identity is used).
    """

    key: str
    kind: str
    default: Any = None
    help: str = ""
    required: bool = False
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    editable: bool = False

    @property
    def is_family(self) -> bool:
        """True for numbered families (``{n}`` in the key)."""
        return "{n}" in self.key

    def family_regex(self) -> re.Pattern[str]:
        """Regex matching the family's keys; group 1 is the number."""
        return re.compile("^" + re.escape(self.key).replace(r"\{n\}", r"(\d+)") + "$")

    def describe(self) -> str:
        """One line for ``--help``: key, kind, default, range, help."""
        bits = [self.kind]
        if self.required:
            bits.append("required")
        elif self.default not in (None, ""):
            bits.append(f"default {self.default}")
        if self.min is not None or self.max is not None:
            bits.append(f"range [{'' if self.min is None else self.min}, {'' if self.max is None else self.max}]")
        if self.choices:
            bits.append("one of " + "|".join(self.choices))
        return f"  {self.key:<28} {self.help} ({', '.join(bits)})"


def convert(param: Param, raw: str, *, conf: ConfFile, line: int | None, key: str) -> Any:
    """Convert and range-check one raw value; ConfigError naming file (the setting's origin), line and key."""
    entry = conf.entries.get(key)
    origin = entry.origin if entry is not None and entry.origin else conf.path

    def fail(msg: str) -> ConfigError:
        return ConfigError(msg, path=origin, line=line, key=key)

    kind = param.kind
    if kind == "bool":
        low = raw.lower()
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        raise fail(f"expected true or false, got {raw!r}")
    if kind in ("int", "float"):
        try:
            number = float(raw)
        except ValueError:
            raise fail(f"expected a number, got {raw!r}") from None
        if not math.isfinite(number):
            raise fail(f"expected a finite number, got {raw!r}")
        if kind == "int":
            if not number.is_integer():
                raise fail(f"expected a whole number, got {raw!r}")
            number = int(number)
        if param.min is not None and number < param.min:
            raise fail(f"{raw} is below the minimum {param.min}")
        if param.max is not None and number > param.max:
            raise fail(f"{raw} is above the maximum {param.max}")
        return number
    if kind == "list":
        return [item.strip() for item in raw.split(",") if item.strip()]
    if kind == "path":
        return str((conf.folder_of(key) / raw).resolve()) if raw and not Path(raw).is_absolute() else raw
    if kind == "proxy":
        match = _PROXY.match(raw)
        if not match or not re.match(r"^[A-Za-z0-9_.\-]+$", match.group(1)):
            raise fail(f"expected a component name or 'identity:tcp -h host -p port', got {raw!r}")
        return match.group(1)
    if kind == "str":
        if param.choices and raw not in param.choices:
            raise fail(f"expected one of {', '.join(param.choices)}, got {raw!r}")
        return raw
    raise ValueError(f"unknown parameter kind {kind!r} for {param.key}")


@dataclass
class Config:
    """A checked configuration: values by key, numbered families by pattern."""

    conf: ConfFile
    params: tuple[Param, ...]
    values: dict[str, Any]
    families: dict[str, dict[int, Any]]
    warnings: list[str]

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def get(self, key: str, default: Any = None) -> Any:
        """The value of ``key``, or ``default`` if it is not declared."""
        return self.values.get(key, default)

    def family(self, pattern: str) -> dict[int, Any]:
        """Values of a numbered family (``RGBDProxy{n}``), by number, ascending."""
        return dict(sorted(self.families.get(pattern, {}).items()))

    def line_of(self, key: str) -> int | None:
        """Line of ``key`` in the file, None if it took its default."""
        entry = self.conf.entries.get(key)
        return entry.line if entry else None

    def error(self, key: str, message: str) -> ConfigError:
        """A ConfigError located at ``key`` (its file -- the .conf, or where a shared setting or
        override came from -- and line; for checks a component makes across keys)."""
        entry = self.conf.entries.get(key)
        path = entry.origin if entry is not None and entry.origin else self.conf.path
        return ConfigError(message, path=path, line=self.line_of(key), key=key)

    def param(self, key: str) -> Param:
        """The declaration of ``key``."""
        for p in self.params:
            if p.key == key:
                return p
        raise KeyError(key)


def resolve(conf: ConfFile, params: Sequence[Param], *, endpoints: Iterable[str] = ()) -> Config:
    """Check ``conf`` against ``params``: convert every value, fill defaults, collect the
    numbered families, fail on a missing required key, warn on unknown keys.

    endpoints: the ``<Adapter>.Endpoints`` keys the component serves (accepted, port ignored).
    """
    exact = {p.key: p for p in params if not p.is_family}
    families = [(p, p.family_regex()) for p in params if p.is_family]
    endpoint_keys = set(endpoints)
    values: dict[str, Any] = {}
    fam_values: dict[str, dict[int, Any]] = {p.key: {} for p, _ in families}
    warnings: list[str] = []

    for key, entry in conf.entries.items():
        if key in exact:
            values[key] = convert(exact[key], entry.value, conf=conf, line=entry.line, key=key)
            continue
        fam = next(((p, m) for p, rx in families if (m := rx.match(key))), None)
        if fam is not None:
            p, match = fam
            fam_values[p.key][int(match.group(1))] = convert(p, entry.value, conf=conf, line=entry.line, key=key)
            continue
        if key in endpoint_keys:
            values[key] = entry.value
            continue
        if entry.shared:  # a deployment's setting for the components that declare it
            continue
        where = entry.where(conf.path)
        if key.startswith("Ice."):
            msg = f"{where}: {key} ignored (Ice settings have no meaning over Zenoh)"
        elif key.endswith(".Endpoints"):
            msg = (f"{where}: {key} ignored: this component serves "
                   f"{', '.join(sorted(endpoint_keys)) or 'no such adapter'}")
        else:
            known = list(exact) + [p.key.replace("{n}", "1") for p, _ in families] + sorted(endpoint_keys)
            close = difflib.get_close_matches(key, known, n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]}?" if close else ""
            msg = f"{where}: unknown key {key}{hint}"
        warnings.append(msg)
        log.warning("%s", msg)

    for key, p in exact.items():
        if key not in values:
            if p.required:
                raise ConfigError("required key is missing", path=conf.path, key=key)
            values[key] = p.default
    return Config(conf, tuple(params), values, fam_values, warnings)

"""``rc-deploy certs FILE``: the secure profile's credentials for a new robot, in the folder its deployment
names (``secure:``), made once and copied to every host of the robot: its own CA, a certificate per
router, a password per user, the routers' ids (``make_credentials`` lists the files). Refuses to
overwrite an existing folder's files without ``--force``.
"""

from __future__ import annotations

import datetime
import ipaddress
import json
import os
import secrets
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

from rclaser.components.runtime.deployment import Deployment, DeploymentError

#: certificate lifetime, days
VALID_DAYS = 3650


def users_of(dep: Deployment) -> list[str]:
    """The users of a deployment's secure profile: each host, each host's router links, the operator, and
    ``ros`` (ROS 2 nodes on rmw_zenoh reaching the robot through ros2-bridge's topics)."""
    hosts = [h.name for h in dep.hosts] or ["local"]
    return [*hosts, *(f"{h}-link" for h in hosts), "operator", "ros"]


def endpoint_host(endpoint: str) -> str:
    """``tls/192.168.1.11:7447`` -> ``192.168.1.11`` (``[::1]`` -> ``::1``)."""
    address = endpoint.split("/", 1)[-1]
    host = address.rsplit(":", 1)[0]
    return host.strip("[]")


def _san(names: list[str]) -> x509.SubjectAlternativeName:
    out: list[x509.GeneralName] = []
    for n in dict.fromkeys(names):
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(n)))
        except ValueError:
            out.append(x509.DNSName(n))
    return x509.SubjectAlternativeName(out)


def router_id() -> str:
    """A random Zenoh id: 32 hex digits, not starting with 0 (Zenoh refuses leading zeros)."""
    while True:
        zid = secrets.token_hex(16)
        if zid[0] != "0":
            return zid


def _write(path: Path, data: bytes, *, secret: bool) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600 if secret else 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())


def make_credentials(dep: Deployment, *, force: bool = False, extra_names: tuple[str, ...] = ()) -> Path:
    """Write the secure profile's folder for the deployment ``dep`` (its ``secure:``); its path.
    DeploymentError if the file names no ``secure`` folder or (without ``force``) the folder already
    holds credentials. The folder:

        ca.pem, ca.key           the robot's own certificate authority (EC P-256, 10 years); keep ca.key off
                                 the robot once the certificates are made
        router-<host>.pem/.key   each host's router certificate, signed by the CA, naming the host's router
                                 address (IP or DNS name of its endpoint), 127.0.0.1 and localhost
        credentials.txt          the routers' user:password dictionary: one user per host (its components),
                                 <host>-link per host (its router's links to the others), ``operator``, and
                                 ``ros`` (ROS 2 nodes, on the ros2-bridge's topics only)
        passwords/<user>         each user's password, alone (0600), for the sessions that log in as it
        ids.json                 each router's Zenoh id (fixed, so the others recognise its links)
        ros-session.json5        a Zenoh session config for ROS 2 nodes on rmw_zenoh (ZENOH_SESSION_CONFIG_URI):
                                 a client of the robot's routers over TLS, logged in as ``ros`` (its paths are
                                 this folder's: regenerate or edit them where the folder is copied)

    Every secret file is written 0600. New certificates and passwords invalidate the copies on the other
    hosts."""
    if dep.secure is None:
        raise DeploymentError(f"{dep.path}: names no secure folder (secure: FOLDER)")
    folder = dep.secure
    if (folder / "credentials.txt").exists() and not force:
        raise DeploymentError(f"{folder} already holds credentials: --force makes new ones (then copy the folder "
                              "to every host again)")
    now = datetime.datetime.now(datetime.UTC)
    robot = dep.robot or dep.path.stem
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"{robot} robot CA")])
    ca = (x509.CertificateBuilder().subject_name(ca_name).issuer_name(ca_name).public_key(ca_key.public_key())
          .serial_number(x509.random_serial_number()).not_valid_before(now)
          .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                       content_commitment=False, key_encipherment=False, data_encipherment=False,
                                       key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
          .sign(ca_key, hashes.SHA256()))
    _write(folder / "ca.key", _key_pem(ca_key), secret=True)
    _write(folder / "ca.pem", ca.public_bytes(serialization.Encoding.PEM), secret=False)
    hosts = [(h.name, h.router) for h in dep.hosts] or [("local", dep.router)]
    for name, endpoint in hosts:
        key = ec.generate_private_key(ec.SECP256R1())
        names = [endpoint_host(endpoint), "127.0.0.1", "localhost", f"{robot}-{name}", *extra_names]
        cert = (x509.CertificateBuilder()
                .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"{robot}-{name}")]))
                .issuer_name(ca_name).public_key(key.public_key()).serial_number(x509.random_serial_number())
                .not_valid_before(now).not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
                .add_extension(_san(names), critical=False)
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                .add_extension(x509.ExtendedKeyUsage([x509.oid.ExtendedKeyUsageOID.SERVER_AUTH,
                                                      x509.oid.ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
                .sign(ca_key, hashes.SHA256()))
        _write(folder / f"router-{name}.key", _key_pem(key), secret=True)
        _write(folder / f"router-{name}.pem", cert.public_bytes(serialization.Encoding.PEM), secret=False)
    passwords = {u: secrets.token_urlsafe(24) for u in users_of(dep)}
    _write(folder / "credentials.txt", "".join(f"{u}:{p}\n" for u, p in passwords.items()).encode(), secret=True)
    for user, password in passwords.items():
        _write(folder / "passwords" / user, password.encode(), secret=True)
    ids = {name: router_id() for name, _ in hosts}
    _write(folder / "ids.json", json.dumps(ids, indent=1).encode(), secret=False)
    ros = {"mode": "client", "connect": {"endpoints": [e for _, e in hosts]},
           "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
           "transport": {"link": {"tls": {"root_ca_certificate": str(folder / "ca.pem")}},
                         "auth": {"usrpwd": {"user": "ros", "password": passwords["ros"]}}}}
    _write(folder / "ros-session.json5", json.dumps(ros, indent=1).encode(), secret=True)
    return folder

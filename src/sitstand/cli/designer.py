"""``sitstand designer``: the live designer, a local web app (``sitstand.designer``)."""

from __future__ import annotations

import ipaddress
import secrets
import signal
import socket

import click

from sitstand.cli import cli
from sitstand.errors import InputError
from sitstand.io import interrupt


def _own_names() -> list[str]:
    """This machine's host name, full name and addresses (for a server on every interface)."""
    names = {socket.gethostname(), socket.getfqdn(), "127.0.0.1", "localhost"}
    try:
        names.update(socket.gethostbyname_ex(socket.gethostname())[2])
    except OSError:
        pass
    return sorted(names)


def _check_free(host: str, port: int) -> None:
    """Refuse, in one line, an address that cannot be served (a port in use, an address
    not of this machine) before anything starts."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except OSError as exc:
        raise InputError(f"--host: {host}: {exc.strerror or exc}") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn binds
        try:
            s.bind(address)
        except OSError as exc:
            raise InputError(f"--port: cannot serve on {host}:{port}: "
                             f"{exc.strerror or exc}") from None


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@cli.command()
@click.option("--port", type=click.IntRange(1, 65535), default=8765, show_default=True,
              help="TCP port to serve on.")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to bind; anything but this machine's loopback is reachable "
                   "from the network (a warning is printed).")
@click.option("--scenario", "scenario_name", default=None, metavar="NAME|FILE",
              help="A preset or a scenario file the page opens with (default: aided-spring).")
@click.option("--workers", type=click.IntRange(1, 8), default=1, show_default=True,
              help="Solver worker processes (pages are shared among them).")
def designer(port: int, host: str, scenario_name: str | None, workers: int) -> None:
    """Serve the live designer: move the person and the device, watch the rise re-solve.

    Prints the page's address and serves until Ctrl-C (exit 0; the solver workers stop
    with it).

    \b
    Example:
      sitstand designer --scenario aided-spring
    """
    from sitstand.designer.state import default_bases, load_base

    if not host.strip() or any(c.isspace() for c in host):
        raise InputError(f"--host: not an address: {host!r}")
    _check_free(host, port)
    bases = default_bases(scenario_name)
    initial = load_base(scenario_name).name if scenario_name else None
    import uvicorn

    from sitstand.designer.app import create_app

    shown = f"[{host}]" if ":" in host else host
    hosts = [f"{shown}:{port}"]
    if _loopback(host):
        hosts += [f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}"]
    else:
        if host in ("0.0.0.0", "::"):  # every interface: the names others reach it by
            hosts += [f"{name}:{port}" for name in _own_names()]
        click.echo(f"warning: --host {host}: the designer is reachable from other machines "
                   "on the network; it has no login beyond the page's token", err=True)
    token = secrets.token_urlsafe(24)
    app = create_app(bases, token=token, hosts=hosts, workers=workers, initial=initial)
    click.echo(f"sitstand designer: http://{shown}:{port}/  (Ctrl-C stops it)")
    config = uvicorn.Config(app, host=host, port=port, log_level="warning", ws="websockets-sansio",
                            lifespan="on", ws_max_size=65536)
    server = uvicorn.Server(config)
    # Ctrl-C: uvicorn shuts down (the workers too), restores the handler it found and
    # raises the SIGINT again; the handler it finds is a no-op, so that the stop it was
    # asked for is not reported as an interrupted run (exit 0, no traceback).
    previous = signal.signal(signal.SIGINT, lambda signum, frame: None)
    try:
        server.run()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGINT, previous)
    interrupt.reset()

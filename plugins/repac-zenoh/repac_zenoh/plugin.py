"""Entry point of ``repac-zenoh``: the ``repac serve`` and ``repac remote`` commands."""

from __future__ import annotations

from repac_core import hookimpl

from . import remote_cli, serve


@hookimpl
def repac_register_commands(register):
    register("serve", "serve this application's robot controller over zenoh (one cell)",
             serve.configure, serve.handler)
    register("remote", "run plans and missions on a served cell, command and follow its tasks",
             remote_cli.configure, remote_cli.handler)

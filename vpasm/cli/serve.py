"""``vpasm serve``: the local teaching page (`vpasm.serve`) on 127.0.0.1 unless told otherwise."""

from __future__ import annotations

import argparse

from rich.console import Console

from .common import EXIT_OK


def cmd_serve(args: argparse.Namespace, out: Console) -> int:
    from ..serve import serve

    limit = {} if args.time_limit is None else {"time_limit": args.time_limit}
    serve(args.host, args.port, args.open, announce=lambda line: print(line, flush=True),
          allow_hosts=args.allow_host, token=args.token, workers=args.workers, **limit)
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``serve``."""
    s = sub.add_parser("serve", help="the lecture, live: a local web page with the program "
                       "editor, the lighting applet's scene, the vertex inspector and the "
                       "class exercises")
    s.add_argument("--port", type=int, default=8000, help="the port (default 8000; 0: any "
                   "free one)")
    s.add_argument("--host", default="127.0.0.1", help="the address to listen on (default "
                   "127.0.0.1: only this machine can reach the page; any loopback address "
                   "works; 0.0.0.0 or this machine's address for a class server)")
    s.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="one more host name the page may be asked by (the name students "
                   "type, e.g. lab-pc.example.edu); repeatable. The address itself is always "
                   "allowed, and for 0.0.0.0 this machine's name too")
    s.add_argument("--token", nargs="?", const="", default=None, metavar="TOKEN",
                   help="require a token on every API call: the printed address carries it "
                   "(?token=...), and the page opened there keeps it. Alone, one is made up "
                   "(recommended for a class server)")
    s.add_argument("--workers", type=int, default=None, metavar="N",
                   help="threads that run renders and picks (default: one per CPU but one, "
                   "at most 4); checks and formatting have their own")
    s.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                   help="how long one render or pick may run before it is stopped with an "
                   "error (default 20)")
    s.add_argument("--open", action="store_true", help="open the page in the browser")
    s.set_defaults(func=cmd_serve)


__all__ = ["add_commands"]

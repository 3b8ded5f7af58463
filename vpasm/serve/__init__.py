"""``vpasm serve``: the lecture, live. A local teaching page (Starlette + uvicorn, plain
HTML/JS/CSS shipped in ``static/``) where the program editor, the scene view, the vertex
inspector and the class exercises all run on vpasm itself: `core` holds what each request
computes, `exercises` the lecture's exercises, `app` the routes and `serve`.

It sits at the top layer beside the command line (tests/test_layers.py)."""

from __future__ import annotations

from .app import create_app, serve

__all__ = ["create_app", "serve"]

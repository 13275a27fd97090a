"""``sugar web``: a live page of a running Sugar system, or of a recording replayed (docs/web.md).

- `state.WebState`: what the page shows, aggregated from plain dicts (pure, unit-tested without ROS).
- `ros_side.WebNode`: the ROS side, on a Context of its own (`ros_sugar.core.spin_thread.SpinThread`);
  `ros_side.RosActor`: what the buttons do, only with ``--allow-actions``.
- `server.WebServer`: aiohttp; the page (``static/``: plain HTML, JS and CSS shipped in the package, no
  CDN, no build step), its state, server-sent events, bounded everywhere.
- `run.run_live`, `run.run_replay`: the ``sugar web`` command.
"""

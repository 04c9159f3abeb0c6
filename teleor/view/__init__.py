"""The browser view of a run: ``teleor run --web``, ``teleor agent --web`` and ``teleor view
TRACE.jsonl`` (docs/view.md).

``fold`` folds trace events (docs/trace.md) into what the page shows, and the timeline
``teleor plot`` draws; ``tracefile`` reads a recorded trace, naming bad lines; ``hub`` is
the live stream between a run and its pages (a trace sink: the fold, a bounded log, the
latest world frame); ``server`` serves the page and its WebSocket (aiohttp); ``controls``
reads the page's control requests; ``agent`` watches an agent process; ``command`` is
``teleor view``; ``options`` holds ``teleor run``'s view options; ``chromium`` and
``screenshot`` drive a headless Chromium (the tests, bench/web.py, ``make screenshot``).
The page's own files are in ``static/``, shipped with the package.
"""

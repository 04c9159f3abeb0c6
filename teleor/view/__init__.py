"""The browser view of a run: ``teleor run --web``, ``teleor agent --web`` and ``teleor view
TRACE.jsonl`` (docs/view.md).

``fold`` folds trace events (docs/trace.md) into what the page shows; ``tracefile`` reads a
recorded trace, reporting bad lines; ``hub`` is the live stream between a run and its
pages (a bounded log, the fold, world frames, control requests); ``server`` serves the
page and its WebSocket (aiohttp); ``controls`` reads control requests; ``command`` is
``teleor view``.  The page's own files are in ``static/`` (shipped with the package).
"""

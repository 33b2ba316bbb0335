"""The browser demo: list atomic actions with durations, watch the factorized EMS motion next to
what the same model makes of the whole description at once (paper table 1, "Ours (full)").

    ems demo                      # http://127.0.0.1:7860 ; --host 0.0.0.0 / --share to expose it
    python demo/app.py            # the same

* :mod:`ems.demo.timeline`  the rows, their controls and checks, the timeline JSON
* :mod:`ems.demo.results`   one click: both motions, their files, one row regenerated
* :mod:`ems.demo.loading`   the model, loaded (and warmed up) behind the page once it is served
* :mod:`ems.demo.app`       the Gradio page wiring them together

Everything a user can do is a plain function of the page's values, tested without a browser.
The app reads no path a user typed: timelines are uploaded as bytes and results are written to a
fresh temporary folder per click (the newest 32 are kept). It binds to 127.0.0.1 unless told otherwise.
"""
from .app import build_app, launch, main

__all__ = ["build_app", "launch", "main"]

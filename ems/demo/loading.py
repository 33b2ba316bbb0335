"""The model behind the demo's page, loaded in the background.

Gradio and the page need no PyTorch, so ``ems demo`` serves the page first and loads PyTorch,
the checkpoint and a first generation of the default example behind it (about half of the start-up
otherwise). The page opens on that example, both bodies moving, which also loads the browser's 3D
viewer before the first click; a click made earlier waits for the model. The language model is
left for the first text that needs it. The checkpoint is checked
without PyTorch before anything is served (:func:`ems.shipped.checkpoint_meta`); what only loading
can find (tensors that do not fit the config) stops ``ems demo`` with its message.
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
import threading
import traceback
from pathlib import Path

from ..errors import EmsError


class DemoModel:
    """An :class:`ems.MotionModel` that may still be loading: ``get()`` waits for it (and its warm-up).

    ``DemoModel(model)`` wraps a loaded model (ready at once); ``DemoModel(checkpoint=FOLDER)``
    (default: ``$EMS_CHECKPOINT`` or the best shipped model) checks the folder now and loads it in
    :meth:`start`."""

    def __init__(self, model=None, checkpoint=None):
        self.model, self.error, self.example = model, None, None
        self.smpl: Path | None = None  # the SMPL model file the 3D results wear (None: the default body)
        self.loaded, self.ready = threading.Event(), threading.Event()
        if model is not None:
            self.checkpoint, self.name, self.actions = None, f"ems-{model.cfg.name}", model.actions
            self.sources = model.sources
            self.loaded.set()
            self.ready.set()
        else:
            from ..shipped import checkpoint_folder, checkpoint_meta, shipped_dir, trained_sources
            from ..text.vocab import trained_actions

            self.checkpoint = checkpoint_folder(checkpoint)
            meta = checkpoint_meta(self.checkpoint)
            # a shipped model by its folder's name (ems-small-hdm05), any other by its preset's
            shipped_here = self.checkpoint.resolve().parent == shipped_dir().resolve()
            self.name = self.checkpoint.name if shipped_here else f"ems-{meta['config'].get('name', 'model')}"
            self.actions = trained_actions(meta)  # what the page suggests, before the model is loaded
            self.sources = trained_sources(meta)  # which data (and terms) the page names

    def start(self, warm: bool = True) -> threading.Thread:
        """Load (if needed) and warm up in a background thread."""
        self.ready.clear()
        thread = threading.Thread(target=self._load, args=(warm,), name="ems-demo-model", daemon=True)
        thread.start()
        return thread

    def get(self, timeout: float = 300):
        """The model, once loaded and warmed up; an :class:`EmsError` if loading failed."""
        if not self.ready.wait(timeout):
            raise EmsError("The model is still loading; try again in a moment.")
        if self.error:
            raise EmsError(self.error)
        return self.model

    def current(self):
        """The model if it is loaded now, else None (never waits)."""
        return self.model if self.loaded.is_set() and not self.error else None

    def _load(self, warm: bool) -> None:
        try:
            if self.model is None:
                from ..model.motion_model import MotionModel

                self.model = MotionModel.from_pretrained(self.checkpoint)
        except EmsError as e:
            self.error = str(e)
        except Exception as e:  # a bug, or a checkpoint damaged in a way nothing checks for
            traceback.print_exc()
            self.error = f"the model could not be loaded ({type(e).__name__}: {e})"
        finally:
            self.loaded.set()
        if warm and not self.error:
            self._warm_up()
        self.ready.set()
        if warm and not self.error:
            # The language model (for texts no feature store holds) is not loaded here: its seconds
            # of CPU would slow the first clicks down. It loads when a row first has such a text
            # (the page's note beside the row needs it), once.
            print(f"ems demo: model {self.name} ready", flush=True)

    def _warm_up(self) -> None:
        """What the first click would otherwise pay for: the default example generated (seed 0,
        sampled, feet planted: what Generate gives for the page as it opens) with its files; the
        result is what the page opens on."""
        from .results import generate_both, results_root
        from .timeline import example_rows

        try:
            root = results_root()
            root.mkdir(parents=True, exist_ok=True)
            folder = Path(tempfile.mkdtemp(prefix="example-", dir=root))  # this process's, removed at exit
            atexit.register(shutil.rmtree, folder, True)
            self.example = generate_both(self.model, example_rows(), 0, folder=folder)
            from ..views import motions  # noqa: F401  (matplotlib, the stick-figure videos' renderer)
        except Exception:  # a failed warm-up only costs the first click its time
            traceback.print_exc()

"""The methods of tables 1, 2 and 4, trained by the same loop on the same data (``cfg.method``).

All of them use EMS's encoders and decoder (same sizes, same text features, same budget) and
implement one interface (:class:`ems.methods.base.Method`): the networks they build, their
training batch, their terms of the objective (:mod:`ems.objective`) and their generation.

* ``ems``          :mod:`ems.methods.factorized`: the paper's method (N_avae + N_cvae)
* ``temos``        :mod:`ems.methods.temos`: whole description -> one latent -> whole sequence
* ``teach``        :mod:`ems.methods.teach`: each action from its and the previous text and the
                   previous action's last frames, one after the other, no connection net
* ``text-context`` :mod:`ems.methods.text_context`: EMS without N_cvae, atoms joined by averaging
"""
from __future__ import annotations

from .. import config
from ..config import EMSConfig
from ..errors import EmsError
from .base import Method
from .factorized import EMSMethod
from .teach import TeachMethod
from .temos import TemosMethod
from .text_context import TextContextMethod

IMPLEMENTATIONS = {cls.name: cls for cls in (EMSMethod, TemosMethod, TeachMethod, TextContextMethod)}
#: each method a config may name (:data:`ems.config.METHODS`, in its order)
METHODS: dict[str, Method] = {name: IMPLEMENTATIONS[name]() for name in config.METHODS}


def method_of(cfg: EMSConfig) -> Method:
    """The method a config trains and generates with."""
    try:
        return METHODS[cfg.method]
    except KeyError:
        raise EmsError(f"method must be one of {', '.join(METHODS)}, got {cfg.method!r}") from None


__all__ = ["METHODS", "Method", "method_of"]

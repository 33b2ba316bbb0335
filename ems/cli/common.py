"""What several commands share: the model, the data and the rig of their arguments."""
from __future__ import annotations

from ..errors import EmsError


def load_model(path):
    """The checkpoint of ``--checkpoint`` (a folder or a shipped model's name; None: the default)."""
    from ..checkpoint import load_model

    return load_model(path)


def dataset(args):
    """The data of ``--data-dir`` (one or several folders); a mix is drawn by the shares of the
    ``small`` preset, the shares the shipped models were trained with."""
    from ..config import preset
    from ..data.sources import open_motion_data

    return open_motion_data(args.data_dir, cache_dir=args.cache_dir, labels=getattr(args, "labels", None),
                            joint_map=getattr(args, "joint_map", None), shares=preset("small").data_shares)


def rig_of(args, out):
    """The rig of ``--rig`` for the output ``out`` (read and checked now), or None."""
    if args.rig is None:
        if args.rig_map or args.rig_units:
            raise EmsError(f"{'--rig-map' if args.rig_map else '--rig-units'} needs --rig, the BVH of your character")
        return None
    from ..export import read_rig_for

    return read_rig_for(out, args.rig, args.rig_map)

"""ems: Elaborative Motion Synthesis (Qian, Urbanek, Hauptmann, Won, ICCV 2023).

Text to 3D human motion, where a long description is factorized into atomic actions, each
with its own duration, generated one by one and then refined and connected into one motion.

Where things are (the layout follows the paper; docs/model.md has the map and the layers):

* ``ems.motion``      a motion: one object with lazily computed views (features, rotations, joints)
* ``ems.skeleton``    SMPL's 22 joints, forward / inverse kinematics
* ``ems.features``    the per-frame representation (section 3.1) and its normalisation
* ``ems.text``        descriptions from labels, prompt engineering and temporal segmentation (3.1)
* ``ems.data``        BVH and ASF/AMC files, the data sources (Bandai-Namco, HDM05, capture folders,
                      HumanML3D / KIT-ML) and their mix, the preparation cache, multi-action sequences,
                      training samples and typed batches
* ``ems.augment``     synthetic samples: mirroring and speed change (section 3.3)
* ``ems.tracks``      simultaneous actions: a gesture layered over body parts (after STMC; not in the paper)
* ``ems.model``       the networks of Figure 2 and their paths (``ems.MotionModel``) and the transition prior
* ``ems.losses``      each loss term; ``ems.objective``: eq. 3 with its weights, the training phases
* ``ems.methods``     EMS and the baselines of tables 1, 2 and 4 as one interface
* ``ems.train``       the training loop; ``ems.generate``: generation and editing; ``ems.evaluate``
* ``ems.views``       stick-figure and shaded-body videos, timelines, stills, animated GLB; ``ems.export``: .npz / .bvh
"""
from .errors import EmsError
from .config import MODEL_FPS
from .features import FEATURE_SIZE, FeatureTransform
from .motion import Motion, Segment, Track
from .skeleton import JOINT_NAMES, Skeleton

__version__ = "0.1.0"
__all__ = ["EmsError", "MotionModel", "FEATURE_SIZE", "MODEL_FPS", "FeatureTransform", "Motion", "Segment", "Track",
           "JOINT_NAMES", "Skeleton", "__version__"]


def __getattr__(name):  # ``ems.MotionModel`` imports torch only when asked for
    if name in ("MotionModel", "EMS"):  # EMS: its name in 0.1 (it holds the baselines too)
        from .model.motion_model import MotionModel

        return MotionModel
    raise AttributeError(f"module 'ems' has no attribute {name!r}")

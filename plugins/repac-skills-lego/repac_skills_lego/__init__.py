"""repac-skills-lego: object-centred LEGO skills on the skills blackboard (expansion stages 2 and 3).

``pick_brick``, ``place_brick`` and ``assemble_brick`` are composite skills on the
motion primitives of ``repac-skills-motion``; ``assign_target`` chooses the brick
for the next assembly step from the blackboard. Skills only: the LEGO application
that uses them (stage-2 products, the stage-3 refill) is ``repac-app-lego``.
"""

from .skills import AssembleBrick, AssignTarget, LegoSkillError, PickBrick, PlaceBrick
from .stock import SUBTYPES

__all__ = ["AssembleBrick", "AssignTarget", "LegoSkillError", "PickBrick", "PlaceBrick", "SUBTYPES"]

"""repac-skills-lego: object-centred LEGO skills on the skills blackboard (expansion stages 2 and 3).

``pick_brick``, ``place_brick`` and ``assemble_brick`` are composite skills on the
motion primitives of ``repac-skills-motion``; ``assign_target`` chooses the brick
for the next assembly step from the blackboard. :mod:`repac_skills_lego.stage2`
builds customised products on the simulated cell; :mod:`repac_skills_lego.stage3`
refills the buffer storage as a mission planned on the knowledge base.
"""

from .skills import AssembleBrick, AssignTarget, LegoSkillError, PickBrick, PlaceBrick
from .world import SUBTYPES

__all__ = ["AssembleBrick", "AssignTarget", "LegoSkillError", "PickBrick", "PlaceBrick", "SUBTYPES"]

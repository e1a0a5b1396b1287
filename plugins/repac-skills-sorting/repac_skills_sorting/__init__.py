"""repac-skills-sorting: the skills order picking adds to those it reuses (motion, LEGO, vision).

``assign_item`` chooses, from the blackboard, a brick of a type and colour that lies
in an area (the table, where ``detect_bricks`` put it): the object-centred step a
stage-2 order plan needs before ``pick_brick`` and ``place_brick``.
"""

from .skills import AssignItem, SortingSkillError, choose_item

__all__ = ["AssignItem", "SortingSkillError", "choose_item"]

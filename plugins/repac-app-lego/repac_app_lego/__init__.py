"""repac-app-lego: the LEGO application of the simulated cell (the paper's example).

Stage 1 (:mod:`repac_app_lego.demo`): predefined products as action plans of
primitive skills with every pose written out. Stage 2 (:mod:`repac_app_lego.stage2`):
customised products from the buffer storage, object-centred plans on the
blackboard. Stage 3 (:mod:`repac_app_lego.stage3`): the storage refill as a
mission planned on the knowledge base. The domain files travel in the wheel
(:data:`repac_app_lego.data.DOMAIN`); ``repac demo`` runs the three stages.
"""

# Stage 2: what the buffer storage holds when a blackboard is made afresh.
# The storage's typed slots are in layout.yaml (storage_<row>_<col>); each slot here
# gets a brick of its type and the colour given. At the first run these become brick
# objects on the blackboard (named after the cell's bricks of that type and colour,
# loose ones first, then those in the trays) and the simulated cell puts them there.
slots:
  storage_0_0: blue
  storage_0_1: green
  storage_0_2: yellow
  storage_0_3: red
  storage_1_0: red
  storage_1_1: red
  storage_1_2: yellow
  storage_1_3: white

name: hello
description: a stage-1 plan of the basic skills, needing no robot
steps:
  - id: hi
    skill: log
    parameters: {message: "hello from repac"}
  - id: pause
    skill: wait
    parameters: {duration: 0.5}
  - skill: log
    parameters: {message: $hi.message}

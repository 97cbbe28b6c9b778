# What my_skills registers, for checking trees without running it (armbt validate/show/schema).
# Written by `armbt declare`; write it again after changing the module.
module: my_skills
skills:
  count_down:
    doc: Count down from `start` once per `every` seconds of backend time, then write `into`.
    params:
      start:
        type: int
        default: 3
        range: [0, 100]
        doc: where to start
      every:
        type: float
        unit: s
        default: 0.5
        range: [0.0, null]
        doc: time per count
      into: {type: key, default: launched, doc: blackboard key set when done, writes: true}
    reads: []
    writes: []

"""A user skill module: registering a skill is importing this file (the tree's `imports:` does it)."""

from armbt.bt import Param, Skill, Status, skill


@skill("count_down")
class CountDown(Skill):
    """Count down from `start` once per `every` seconds of backend time, then write `into`."""

    params = [
        Param("start", "int", default=3, range=(0, 100), doc="where to start"),
        Param("every", "float", unit="s", default=0.5, range=(0.0, None), doc="time per count"),
        Param("into", "key", writes=True, default="launched", doc="blackboard key set when done"),
    ]

    def initialise(self):
        super().initialise()
        self.left = self.params["start"]
        self.next = self.clock.now() + self.params["every"]

    def update(self):
        if self.clock.now() >= self.next - 1e-9:
            self.left -= 1
            self.next += self.params["every"]
        if self.left > 0:
            return Status.RUNNING
        self.blackboard[self.params["into"]] = True
        return Status.SUCCESS

"""MAVProxy's `module load leeway` (the top-level module `leeway` imports this).

Commands: `leeway start`, `leeway hold`, `leeway resume` (MISSION_START and
DO_PAUSE_CONTINUE to component 191, signed when MAVProxy's `signing` module has a key; sent
as soon as the daemon's heartbeat has been heard), `leeway status` (the status view's text),
`leeway map FILE` (a `leeway policy map` document, for heights above ground and the
predicted end cells). The console shows each phase change, each decision and each answer
as it comes (and the phase in the GUI console's status bar, when there is one).
"""
import time

from MAVProxy.modules.lib import mp_module

from . import mapdata as md
from . import schema as sch
from . import status
from .state import GcsState

USAGE = "usage: leeway <start|hold|resume|status|map FILE>"


class LeewayModule(mp_module.MPModule):
    def __init__(self, mpstate):
        # multi_vehicle: MAVProxy passes a module only the primary vehicle's heartbeats unless
        # it says so, and the daemon's heartbeat (component 191) is how we know it is there.
        super().__init__(mpstate, "leeway", "the leeway daemon: state and commands", public=True,
                         multi_vehicle=True)
        self.state = GcsState()
        self.queued = []
        self.add_command("leeway", self.cmd_leeway, "leeway daemon control",
                         ["<start|hold|resume|status>", "map (FILENAME)"])
        self.say_line("leeway: loaded (component %d); %s" % (sch.COMPONENT, USAGE))

    def say_line(self, text):
        self.console.writeln(text)

    def cmd_leeway(self, args):
        if not args:
            self.say_line(USAGE)
            return
        verb = args[0]
        if verb in sch.COMMANDS:
            if self.state.daemon_up(time.monotonic()):
                self.send(verb)
            else:
                self.queued.append(verb)
                self.say_line("leeway: %s queued until the daemon's heartbeat is heard" % verb)
        elif verb == "status":
            for line in status.lines(self.state, time.monotonic()):
                self.say_line(line)
        elif verb == "map" and len(args) == 2:
            try:
                self.state.map = md.load(args[1])
                self.say_line("leeway: map of %s loaded" % self.state.map.name)
            except md.MapDataError as e:
                self.say_line("leeway: %s" % e)
        else:
            self.say_line(USAGE)

    def send(self, verb):
        c = sch.COMMANDS[verb]
        target = self.state.vehicle[0] if self.state.vehicle else self.target_system
        self.master.mav.command_long_send(target, sch.COMPONENT, c["command"], 0, c["param1"],
                                          0, 0, 0, 0, 0, 0)
        self.state.command_sent(verb)
        self.say_line("leeway: %s sent" % verb)

    def idle_task(self):
        if self.queued and self.state.daemon_up(time.monotonic()):
            verbs, self.queued = self.queued, []
            for v in verbs:
                self.send(v)

    def mavlink_packet(self, m):
        events = self.state.feed(m, time.monotonic())
        for line in status.event_lines(self.state, events):
            self.say_line(line)
        if "phase" in events:
            self.console.set_status("leeway", "leeway: %s" % self.state.phase, row=4)


def init(mpstate):
    return LeewayModule(mpstate)

"""Exit statuses of every node and script of the stack, one meaning each (listed in docs/ros-interface.md).

No ROS import: the nodes, bringup and the offline scripts all read them from here.
"""
from __future__ import annotations

OK = 0
ERROR = 1                # an unexpected error (the one-line message says which; DELTA_DEBUG=1 for the traceback)
USAGE = 2                # a bad command line (argparse's own status)
BAD_PARAMETER = 3        # a node's start-up ROS parameter is not allowed (the line names it and its range)
BAD_INPUT = 4            # a script's input file is unreadable or incomplete (a broken bag, a missing topic)
DIVERGED = 5             # delta_plant: the simulation diverged (loop-closure error above max_loop_error)
WRITE_FAILED = 6         # delta_recorder: the bag could not be created or written (disk full, read-only)
NODE_FAILED = 7          # bringup: a node exited with an error (its name and log tail are printed)
TIMED_OUT = 8            # bringup: the run made no progress or did not end in time
RECORDING_INCOMPLETE = 9   # bringup --record: the bag holds fewer messages than the publishers sent
SAFE_STOPPED = 10        # bringup: the safe stop latched during the run (the line says why; metrics still printed)
INTERRUPTED = 130        # SIGINT/SIGTERM (128 + SIGINT, the shell's convention)

MEANINGS = {
    OK: 'success',
    ERROR: 'unexpected error (one line; DELTA_DEBUG=1 adds the traceback)',
    USAGE: 'bad command line',
    BAD_PARAMETER: "a node's start-up parameter is not allowed",
    BAD_INPUT: "a script's input file is unreadable or incomplete",
    DIVERGED: 'delta_plant: the simulation diverged',
    WRITE_FAILED: 'delta_recorder: the bag could not be created or written',
    NODE_FAILED: 'bringup: a node failed',
    TIMED_OUT: 'bringup: no progress, or not done in time',
    RECORDING_INCOMPLETE: 'bringup: the recording holds fewer messages than were sent',
    SAFE_STOPPED: 'bringup: the safe stop latched during the run (its metrics include the stopped part)',
    INTERRUPTED: 'interrupted (SIGINT/SIGTERM)',
}

"""The CiA 402 power state machine, both sides (no ROS import).

The master's side reads a drive's state from its statusword and picks the controlword that moves it
one transition toward a target, from canopen's own tables (:class:`canopen.profiles.p402.State402`:
the statusword masks, the controlword of each transition, the path through the states).
:class:`DriveStateMachine` is the drive's side, for the simulated drives: the device control
commands of CiA 402 (the controlword's bits 0-3 and 7) and the transitions they cause, numbered as
in the profile's state diagram.
"""
from __future__ import annotations

from canopen.profiles.p402 import State402

NOT_READY = 'NOT READY TO SWITCH ON'
SWITCH_ON_DISABLED = 'SWITCH ON DISABLED'
READY = 'READY TO SWITCH ON'
SWITCHED_ON = 'SWITCHED ON'
OPERATION_ENABLED = 'OPERATION ENABLED'
QUICK_STOP = 'QUICK STOP ACTIVE'
FAULT_REACTION = 'FAULT REACTION ACTIVE'
FAULT = 'FAULT'
STATES = (NOT_READY, SWITCH_ON_DISABLED, READY, SWITCHED_ON, OPERATION_ENABLED, QUICK_STOP, FAULT_REACTION, FAULT)

CW_FAULT_RESET = 0x0080             # bit 7: a rising edge resets a fault (transition 15)
CYCLIC_SYNCHRONOUS_TORQUE = 10      # 0x6060 / 0x6061

# the statusword a drive shows in each state: the profile's bits 0-3, 5 and 6, voltage enabled
# (bit 4) where the power stage is on, remote (bit 9) always
STATUSWORD = {NOT_READY: 0x0200, SWITCH_ON_DISABLED: 0x0240, READY: 0x0231, SWITCHED_ON: 0x0233,
              OPERATION_ENABLED: 0x0237, QUICK_STOP: 0x0217, FAULT_REACTION: 0x021F, FAULT: 0x0218}


def state_of(statusword: int) -> str:
    """The state a statusword shows ('UNKNOWN' for a pattern the profile does not define)."""
    for state, (mask, value) in State402.SW_MASK.items():
        if statusword & mask == value:
            return state
    return 'UNKNOWN'


def controlword_toward(state: str, target: str, last_controlword: int = 0, reset_fault: bool = False) -> int:
    """The controlword that takes a drive in ``state`` one transition toward ``target``.

    FAULT is left only when ``reset_fault`` (a reset was asked for): the fault reset is a rising edge
    of bit 7, so after a controlword with bit 7 set the next one clears it. A QUICK STOP target is
    reached from OPERATION ENABLED only; from any other state the drive is held where it is (its power
    stage gives no torque there), never moved through operation. States the master cannot command
    (not ready, fault reaction: the drive leaves them by itself) get 'disable voltage'."""
    if state == target:
        return _hold(state)
    if state == FAULT:
        if not reset_fault:
            return State402.CW_DISABLE_VOLTAGE
        return 0x0000 if last_controlword & CW_FAULT_RESET else CW_FAULT_RESET
    if target == QUICK_STOP and state != OPERATION_ENABLED:
        return _hold(state)
    if (state, target) in State402.TRANSITIONTABLE:
        return State402.TRANSITIONTABLE[(state, target)]
    step = State402.next_state_indirect(state)
    if step is None or (state, step) not in State402.TRANSITIONTABLE:
        return State402.CW_DISABLE_VOLTAGE
    return State402.TRANSITIONTABLE[(state, step)]


def _hold(state: str) -> int:
    """The controlword that keeps a drive where it is."""
    return {SWITCH_ON_DISABLED: State402.CW_DISABLE_VOLTAGE, READY: State402.CW_SHUTDOWN,
            SWITCHED_ON: State402.CW_SWITCH_ON, OPERATION_ENABLED: State402.CW_OPERATION_ENABLED,
            QUICK_STOP: State402.CW_QUICK_STOP}.get(state, State402.CW_DISABLE_VOLTAGE)


def command_of(controlword: int) -> str | None:
    """The device control command of a controlword (CiA 402's table; bit 7 is handled apart)."""
    if controlword & 0x0082 == 0x0000:
        return 'disable voltage'
    if controlword & 0x0086 == 0x0002:
        return 'quick stop'
    if controlword & 0x0087 == 0x0006:
        return 'shutdown'
    if controlword & 0x008F == 0x0007:
        return 'switch on'          # also 'disable operation' (the same bits)
    if controlword & 0x008F == 0x000F:
        return 'enable operation'   # also 'switch on + enable operation'
    return None


# (state, command) -> (next state, transition number of the profile's diagram)
TRANSITIONS = {
    (SWITCH_ON_DISABLED, 'shutdown'): (READY, 2),
    (READY, 'switch on'): (SWITCHED_ON, 3),
    (READY, 'enable operation'): (OPERATION_ENABLED, 4),    # 3 then 4 in one command
    (SWITCHED_ON, 'enable operation'): (OPERATION_ENABLED, 4),
    (OPERATION_ENABLED, 'switch on'): (SWITCHED_ON, 5),     # disable operation
    (SWITCHED_ON, 'shutdown'): (READY, 6),
    (READY, 'disable voltage'): (SWITCH_ON_DISABLED, 7),
    (READY, 'quick stop'): (SWITCH_ON_DISABLED, 7),
    (OPERATION_ENABLED, 'shutdown'): (READY, 8),
    (OPERATION_ENABLED, 'disable voltage'): (SWITCH_ON_DISABLED, 9),
    (SWITCHED_ON, 'disable voltage'): (SWITCH_ON_DISABLED, 10),
    (SWITCHED_ON, 'quick stop'): (SWITCH_ON_DISABLED, 10),
    (OPERATION_ENABLED, 'quick stop'): (QUICK_STOP, 11),
    (QUICK_STOP, 'disable voltage'): (SWITCH_ON_DISABLED, 12),
    (QUICK_STOP, 'enable operation'): (OPERATION_ENABLED, 16),   # quick stop option codes 5-8
}


class DriveStateMachine:
    """A drive's power state machine. :meth:`controlword` applies a master's command; :meth:`fault`
    is the drive's own fault (an over-current, a following error): fault reaction, then FAULT.
    ``transitions`` lists the numbered transitions taken (the tests compare with the profile)."""

    def __init__(self):
        self.state = NOT_READY
        self.transitions: list[int] = []
        self._last_controlword = 0
        self.step_automatic()           # transition 1 once initialised (0 happened at power-on)

    @property
    def statusword(self) -> int:
        return STATUSWORD[self.state]

    @property
    def torque_enabled(self) -> bool:
        """True only in OPERATION ENABLED, where the power stage drives the motor (quick stop brakes)."""
        return self.state == OPERATION_ENABLED

    def step_automatic(self) -> None:
        if self.state == NOT_READY:
            self._go(SWITCH_ON_DISABLED, 1)
        elif self.state == FAULT_REACTION:
            self._go(FAULT, 14)

    def fault(self) -> None:
        if self.state not in (FAULT_REACTION, FAULT):
            self._go(FAULT_REACTION, 13)

    def controlword(self, word: int) -> str:
        rising_reset = word & CW_FAULT_RESET and not self._last_controlword & CW_FAULT_RESET
        self._last_controlword = word
        if self.state == FAULT:
            if rising_reset:
                self._go(SWITCH_ON_DISABLED, 15)
            return self.state
        if word & CW_FAULT_RESET:
            return self.state               # a fault reset outside FAULT does nothing
        command = command_of(word)
        nxt = TRANSITIONS.get((self.state, command))
        if nxt is not None:
            self._go(*nxt)
        return self.state

    def _go(self, state: str, number: int) -> None:
        self.state = state
        self.transitions.append(number)

"""What the pythonfmu FMUs' binary (``shim/status_shim.c``) and their Python half (``slave.py``) agree on.

The binary is compiled with these as ``-D`` definitions (`definitions`, used
by `quadcosim.fmus.shim.compile_shim`), so the two sides cannot drift apart.
"""

#: Bits of what the binary asks `QuadcosimSlave._shim_exchange` to do: step, refresh the outputs, refresh the
#: parameters (none: only answer).
EXCHANGE_STEP, EXCHANGE_OUTPUTS, EXCHANGE_PARAMETERS = 1, 2, 4
#: What the binary tells it (a bit): the inputs are all finite, so a step need not check them.
FLAG_INPUTS_FINITE = 1
#: Bits of its answer: the step was refused, log messages wait, initialisation has ended, the instance is
#: terminated (by fmi2Terminate or an error), initialisation has begun.  The last three are the FMI state
#: machine's state, which the binary keeps, of a restored FMU state.
ANSWER_REFUSED, ANSWER_LOGGED, ANSWER_INITIALIZED, ANSWER_TERMINATED, ANSWER_INITIALIZING = 1, 2, 4, 8, 16
#: Attribute of ``sys`` where `QuadcosimSlave.__init__` files each new instance under its thread's ident.
NEW_SLAVES = "_quadcosim_new_slaves"
#: Name under which the FMU carries pythonfmu's own library, beside the binary.
INNER_NAME = "pythonfmu-export.so"
#: Resource telling the binary which Python to load in a host that is not a Python process.
PYTHON_RUNTIME = "python-runtime.txt"


def definitions() -> list[str]:
    """The C compiler's ``-D`` options that give the binary these values."""
    values = {name: value for name, value in globals().items() if name.isupper()}
    return [f"-D{name}={value}" if isinstance(value, int) else f'-D{name}="{value}"' for name, value in values.items()]

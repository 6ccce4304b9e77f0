"""The demo's errors: why it cannot go on.

:func:`fivebfive_sim_bridge.demo.cli.main` prints the message and exits with status 1.
"""


class DemoError(RuntimeError):
    """The demo cannot go on (a process died, a reply never came).

    The message says what and why.
    """


class ReplyTimeout(DemoError):
    """A reply did not come in time."""

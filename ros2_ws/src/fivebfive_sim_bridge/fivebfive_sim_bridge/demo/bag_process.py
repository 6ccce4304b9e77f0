"""Writing the demo's bag in a child process, while the demo's own process draws the figures.

:class:`BagWriting` pickles what :func:`.bag.write_bag` needs to a file next to the bag and starts
a child with the parent's interpreter and import path that runs :func:`main` on it (``python -c``:
``-m`` would warn, the demo package imports this module); the child writes the bag and prints its
summary as its last line (JSON, with ``write_s``, the seconds it took).
Not ``multiprocessing``: its spawn method re-runs the user's main script in the child and leaves a
resource-tracker process behind in the parent's, and fork copies a process full of DDS threads
(``fivebfive_sim_bridge.sim_worker`` starts its child the same way, for the same reasons).
"""

import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

from .bag import write_bag
from .errors import DemoError

_CHILD = f"from {__name__} import main; raise SystemExit(main())"


class BagWriting:
    """The bag of ``path`` being written by a child process; :meth:`result` waits for it.

    Parameters
    ----------
    path : pathlib.Path
        The bag's directory (replaced).
    recorder, robot_key, taught, paths
        As :func:`.bag.write_bag` takes them.
    """

    def __init__(self, path, recorder, robot_key, taught, paths):
        self._request = path.parent / f'.{path.name}-request.pickle'
        self._request.parent.mkdir(parents=True, exist_ok=True)
        with self._request.open('wb') as file:
            pickle.dump((path, recorder, robot_key, taught, paths), file, pickle.HIGHEST_PROTOCOL)
        self._child = subprocess.Popen(
            [sys.executable, '-c', _CHILD, str(self._request)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            text=True,
            env={**os.environ, 'PYTHONPATH': os.pathsep.join(sys.path)},
        )

    def result(self):
        """The bag's summary (:func:`.bag.write_bag`'s, with ``write_s``).

        Raises
        ------
        DemoError
            When the child failed (its traceback went to the demo's stderr).
        """
        try:
            output, _ = self._child.communicate()
        finally:
            self._request.unlink(missing_ok=True)
        if self._child.returncode != 0:
            raise DemoError(f"writing the bag failed (exit status {self._child.returncode})")
        # The summary is the last line: PyBullet prints to stdout on connecting (..link_poses).
        return json.loads(output.splitlines()[-1])


def main(argv=None):
    """The child's side: write the bag the request file describes, print the summary."""
    (request,) = sys.argv[1:] if argv is None else argv
    with Path(request).open('rb') as file:
        arguments = pickle.load(file)
    started = time.monotonic()
    summary = write_bag(*arguments)
    print(json.dumps(summary | {'write_s': time.monotonic() - started}))
    return 0

"""Files a package installs to ``share/<package>/`` (URDF, parameter files), found from anywhere.

Looked for, in turn: next to the package's sources (the project's venv holds editable installs,
which install no ``data_files``); in ``<sys.prefix>/share/<package>`` (where ``pip install`` of the
package puts its ``data_files``); where the ament index says (a colcon install, or any sourced
ROS workspace).

Run ``python -m fivebfive_planner.ros.share PACKAGE RELATIVE_PATH`` to print a file's path,
e.g. for ``--params-file``.
"""

import importlib.util
import sys
from pathlib import Path


def share_file(package, relative_path):
    """The path of a file that ``package`` installs to ``share/<package>/<relative_path>``.

    Parameters
    ----------
    package : str
        The ROS package, which is also its Python package (``fivebfive_planner``, ...).
    relative_path : str or pathlib.Path
        Inside the package's source directory (where setup.py is) and its share directory, e.g.
        ``'config/planner_node.yaml'``.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        If neither the sources nor the ament index hold it; the message says where it looked.
    """
    spec = importlib.util.find_spec(package)
    if spec is None or spec.origin is None:
        raise FileNotFoundError(f"{relative_path}: there is no Python package {package!r}")
    source = Path(spec.origin).resolve().parent.parent / relative_path
    if source.is_file():
        return source
    pip_installed = Path(sys.prefix) / 'share' / package / relative_path
    if pip_installed.is_file():
        return pip_installed
    try:
        from ament_index_python.packages import get_package_share_directory

        installed = Path(get_package_share_directory(package)) / relative_path
    except (ImportError, LookupError, OSError) as error:
        # OSError: no AMENT_PREFIX_PATH; LookupError: the package is not in the index.
        raise FileNotFoundError(
            f"{relative_path} is neither at {source} nor at {pip_installed}, and the ament index "
            f"cannot say where {package} is installed ({error})"
        ) from error
    if not installed.is_file():
        raise FileNotFoundError(f"{relative_path} is neither at {source} nor at {installed}")
    return installed


def main(argv=None):
    """Print the path of ``share_file(PACKAGE, RELATIVE_PATH)``; exit status 1 if there is none."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(
            "usage: python -m fivebfive_planner.ros.share PACKAGE RELATIVE_PATH", file=sys.stderr
        )
        return 2
    try:
        print(share_file(*argv))
    except FileNotFoundError as error:
        print(error, file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

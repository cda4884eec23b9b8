"""sharecast.viewer — look around a secret-shared volume interactively, as its trusted client.

* :func:`open_volume` / :class:`RemoteVolume` (:mod:`.api`): views to numpy with their
  guarantee, orbits, and the web viewer (in Jupyter too);
* :class:`ViewerServer` (:mod:`.server`): the local web application ``sharecast viewer``;
* :mod:`.session`: adaptive quality (fast frames while moving, a verify frame on settle,
  latest request wins); :mod:`.quality`, :mod:`.camera`, :mod:`.status`;
* :mod:`.access`: loopback, token, Host/Origin checks; :mod:`.app`: the page and protocol;
* :mod:`.demo`: a volume published on local datacenter processes.

Uses :mod:`sharecast.net` (through :mod:`._netclient` only); nothing imports this package
except the CLI.
"""

from ._netclient import Credentials
from .api import RemoteVolume, View, open_volume
from .camera import NAMED_VIEWS, ViewState
from .server import ViewerServer
from .session import Frame, Settings
from .status import DatacenterState, Guarantee

__all__ = [
    "Credentials",
    "DatacenterState",
    "Frame",
    "Guarantee",
    "NAMED_VIEWS",
    "RemoteVolume",
    "Settings",
    "View",
    "ViewState",
    "ViewerServer",
    "open_volume",
]

"""End-to-end tasks that drive the simulator and the controller as processes over the wire.

* :mod:`.demo`  ``wary demo``: learn, simulate and control the cat/chair scene;
* :mod:`.sweep` the sweeping task: brush, dust pan, crumbs and vases.

The top of the library: may import every layer below, never the command line.
"""

"""One module per built-in ``wary`` sub-command, each of the same shape; the option groups they share.

A command module ``wary.controller.commands.NAME``:

* ``add_parser(sub)`` registers the sub-command with :func:`.options.add_command` (its summary,
  its description and ``run``), then adds its own options and the shared groups of
  :mod:`.options` (``--arm``/``--namespace``, the network, ``--plane-origin``, ``--duration``,
  ``--timeout``, ``X Y Z``);
* ``run(args) -> int`` turns the parsed values into the library's objects (the ``*_from_args``
  helpers of :mod:`.options`, or the command's own: errors name the option), calls the library
  and prints; it returns the exit code.

**Imports.** At module level a command imports only the standard library, this package
(:mod:`.options`, :mod:`.stop_signals`) and the library's modules of defaults, which import
nothing but the standard library (:mod:`wary.controller.learning.options`,
:mod:`wary.controller.wire.keys`, :mod:`wary.controller.wire.certs`, ...); everything else is
imported inside ``run()``. So ``wary --help``, which builds every command's parser, loads neither
numpy nor pydantic, numba, Zenoh or PyBullet (``tests/test_cli_options.py`` checks it), and a
command loads only what it runs.

**Defaults** live in the library: an option the user leaves out is not passed on
(:func:`.options.from_args`, :func:`.options.given`), so that the library's default applies, and
the help reads the default from the library where a standard-library-only module holds it. Where
the library keeps the default in a heavy module (``ServiceSettings``, ``SimConfig``,
``DemoOptions``), the help quotes it and a test checks that the two agree.
"""

"""``wary learn``: demonstrations -> a model (NLPCA, the nominal skill, the IOC per class).

* :mod:`.options`  :class:`~.options.LearnOptions`, the choices of ``wary learn`` and their defaults;
* :mod:`.pipeline` the learning pipeline;
* :mod:`.cache`    a model learned once per demonstrations folder's content, cached on disk.

The only package besides :mod:`wary.controller.ioc` itself that imports the IOC.
"""

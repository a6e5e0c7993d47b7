"""``wary learn``: demonstrations -> a model (NLPCA, the nominal skill, the IOC per class).

* :mod:`.options`  :class:`~.options.LearnOptions`, the choices of ``wary learn`` and their defaults;
* :mod:`.pipeline` the learning pipeline;
* :mod:`.cache`    a model learned once per demonstrations folder's content, cached on disk;
* :mod:`.class_folder` the demonstrations' own ``obstacle_classes/``, used by the fit and copied into the model;
* :mod:`.keepout`  the check before fitting: demonstrations that pass inside a class's keep-out;
* :mod:`.class_report` what each learned class takes from elsewhere, and from where.

The only package besides :mod:`wary.controller.ioc` itself that imports the IOC.
"""

"""A learned model: its types (:mod:`.types`), its directory on disk (:mod:`.files`) and the MPC
settings it has unless it says otherwise (:mod:`.defaults`).

What ``wary learn`` writes and ``wary plan`` / ``wary run`` read. Imports the base, problem and
skill layers and ``wary.obstacle_classes`` (learned classes are class YAML files); never the IOC,
so that the runtime can read a model without the training code.
"""

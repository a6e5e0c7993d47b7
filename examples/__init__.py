"""The shipped examples, installed as the data package ``wary.examples``: demonstrations and scenes.

``planar/`` (the two-wall task, ``wary demo``), ``sweep/`` (``wary sweep``) and ``spatial/`` (the 3-D
reach); each folder's ``generate.py`` rewrites it. Nothing here is imported by wary: the commands
read the files, found beside the package (``wary/examples``) in an installed wheel as in a checkout.
"""

"""``localillum lab``: the lecture's local illumination models on sliders, the NumPy raster live
beside a progressively converging Mitsuba render, the error measured as you drag (docs/lab.md).

Modules: ``controls`` (the control table and its validation), ``presets`` (topic presets with
their questions), ``state`` (a client's state and the scene it edits), ``progressive`` (the Mitsuba
worker), ``measures`` (the numbers with their noise), ``engine`` (the render queue and the client
sessions), ``server`` and ``page`` (the web server, Tornado, and its page), ``snapshot`` ("save
this state"), ``widgets`` (the same controls in Jupyter), ``command`` (the subcommand).

Importing this package loads nothing: the server stack and Mitsuba load when a lab starts.
"""

"""The ``localillum`` command line: the one package above all others.

It is the only module that imports every layer (``localillum`` <- ``reference`` <- ``comparison``
<- ``localillum_cli``); ``localillum render`` still loads no Mitsuba (the reference and report
commands import their layers when they run).
"""

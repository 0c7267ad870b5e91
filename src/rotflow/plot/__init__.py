"""Pictures: matplotlib figures and animations (:mod:`~rotflow.plot.figures`, :mod:`~rotflow.plot.drawing`),
the browser viewer (:mod:`~rotflow.plot.viewer` with ``viewer.js``) and image slices
(:mod:`~rotflow.plot.slices`). Needs the ``plot`` (and for the viewer ``view``) extra."""

"""The evaluation's measurements, one module per report section; each function measures
one data set and returns a typed result of :mod:`sharecast.eval.results`.

The per-scheme work is here (default parameters, which share images to time or compare);
the report (:mod:`sharecast.eval.report`) only renders the results.
"""

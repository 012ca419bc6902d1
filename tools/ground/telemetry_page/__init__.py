"""The live telemetry page (`adcs tlm serve`): store, sources, Bokeh page, server, browser."""

"""rotorjax.plots"""

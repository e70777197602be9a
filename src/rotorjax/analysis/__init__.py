"""rotorjax.analysis"""

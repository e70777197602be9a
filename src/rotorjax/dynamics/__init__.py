"""rotorjax.dynamics"""

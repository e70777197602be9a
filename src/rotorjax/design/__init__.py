"""rotorjax.design"""

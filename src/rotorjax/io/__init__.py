"""rotorjax.io"""

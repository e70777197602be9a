"""rotorjax.reduction"""

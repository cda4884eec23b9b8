"""sharecast.schemes"""

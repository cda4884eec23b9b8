"""sharecast.eval"""

"""sharecast.render"""

"""sharecast.field"""

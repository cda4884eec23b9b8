"""sharecast.net"""

"""sharecast.sharing"""

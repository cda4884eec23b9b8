"""The report's sections: each module measures (``measure*``) and writes (``write``) one."""

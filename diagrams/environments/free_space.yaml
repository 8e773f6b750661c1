# No environment: the slave moves freely (its tip port is still metered).
type: FreeSpace

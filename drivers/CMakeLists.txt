# Driver plugins: one folder per driver, listed in one explicit registry (drivers/registry.h).

"""The engine: plan (resolve once), schedule, the loop and its observers."""

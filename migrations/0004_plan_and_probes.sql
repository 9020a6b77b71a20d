-- What a sweep's reads need of its points (for the stability map: each point's
-- resolved numerics), computed once at submission so a read never expands the
-- spec again under limits changed since. Opaque JSON to the queue; NULL for
-- sweeps stored before.
ALTER TABLE sweeps ADD COLUMN plan TEXT;
-- The run's probes (`output.probes`: p at points in space and time, JSON), which
-- the convergence groups' GCI reads; NULL for runs without probes.
ALTER TABLE results ADD COLUMN probes TEXT;

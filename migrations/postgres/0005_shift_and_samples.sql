-- What the convergence reads need beyond the errors: the run's signed shift
-- against the exact field at t_end (m; it separates space and time orders), and
-- its field samples (`output.samples`, JSON), on which self-convergence compares
-- grids. NULL for runs without them, and for results stored before.
ALTER TABLE results ADD COLUMN shift DOUBLE PRECISION;
ALTER TABLE results ADD COLUMN samples TEXT;

-- The spacing and Courant number a run used, which can differ from the grid's
-- values (the spacing is fitted to the domain, dt shrinks to end on t_end):
-- convergence fits and stability maps read these. NULL for results written before.
ALTER TABLE results ADD COLUMN dx DOUBLE PRECISION;
ALTER TABLE results ADD COLUMN cfl DOUBLE PRECISION;

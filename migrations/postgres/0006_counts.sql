-- What a sweep's counts mean (README "Points, jobs, attempts and progress").
-- `points`: the grid points of the sweep, i.e. the jobs its submission created; a
-- search sweep grows follow-up jobs beyond them. Sweeps stored before: the jobs
-- inserted with the sweep (they share its created_at; follow-ups come later).
ALTER TABLE sweeps ADD COLUMN points BIGINT NOT NULL DEFAULT 0;
UPDATE sweeps SET points = (SELECT COUNT(*) FROM jobs
                            WHERE jobs.sweep_id = sweeps.id AND jobs.created_at = sweeps.created_at);
-- `max_jobs`: the most jobs the sweep can grow to (its points for a plain grid, points
-- times the search's most runs per point for a search). Sweeps stored before: the
-- jobs they have.
ALTER TABLE sweeps ADD COLUMN max_jobs BIGINT NOT NULL DEFAULT 0;
UPDATE sweeps SET max_jobs = (SELECT COUNT(*) FROM jobs WHERE jobs.sweep_id = sweeps.id);
-- The attempt that computed a result: its own attempt for a computed result, the
-- computing attempt of its source for a copy (whose `attempt` is 0). NULL for copies
-- stored before.
ALTER TABLE results ADD COLUMN origin_attempt BIGINT;
UPDATE results SET origin_attempt = attempt WHERE attempt > 0;

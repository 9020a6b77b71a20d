-- Chains of jobs: a job may carry executor state (JSON) that its follow-up jobs
-- continue from, e.g. the bracket of a stability search. Follow-ups are inserted in
-- the transaction that completes the job that asked for them.
ALTER TABLE jobs ADD COLUMN chain TEXT CHECK (chain IS NULL OR json_valid(chain));

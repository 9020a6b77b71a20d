-- Chains of jobs (migrations/0002_chains.sql): executor state a job's follow-ups
-- continue from.
ALTER TABLE jobs ADD COLUMN chain TEXT CHECK (chain IS NULL OR chain::json IS NOT NULL);

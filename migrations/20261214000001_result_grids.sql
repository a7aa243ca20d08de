-- Two more result rasters per finished run, stored like max_depth_asc (the CLI's files, byte
-- for byte). NULL for results stored before this migration.
ALTER TABLE extents ADD COLUMN arrival_time_asc TEXT;   -- the CLI's arrival_time.asc
ALTER TABLE extents ADD COLUMN max_velocity_asc TEXT;   -- the CLI's max_velocity.asc

"""The vehicle's own tables and rules, as ArduSub keeps them: mode numbers, parameters, failsafes, the task scheduler."""

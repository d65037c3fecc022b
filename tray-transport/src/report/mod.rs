//! Logs, summaries and plots of closed-loop runs.

//! Hardware-in-the-loop tests: run with `--features hardware` and a real IWR1843 + DCA1000.

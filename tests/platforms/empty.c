/* The body of a DLL that only forwards (synch.def). */

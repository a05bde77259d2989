from fenics_barring.cli import main

raise SystemExit(main())

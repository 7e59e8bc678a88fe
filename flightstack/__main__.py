from flightstack.cli import main

raise SystemExit(main())

from diffusebot_cli.cli import main

# Guarded: worker processes started with "spawn" (runs/evaluate.py) re-import the main module.
if __name__ == "__main__":
    main()

"""The REST service: ``create_app(settings)`` builds the FastAPI app (one router per resource)."""

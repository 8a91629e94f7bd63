# BAD: workers must be a whole number
workers: many
